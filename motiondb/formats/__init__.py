"""File formats MotionDB reads and writes: C3D, MMM XML, URDF, OpenSim."""
