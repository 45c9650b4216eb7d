"""File formats MotionDB reads and writes: C3D, MMM XML (motions and models), URDF, OpenSim."""
