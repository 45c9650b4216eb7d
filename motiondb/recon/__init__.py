"""Reconstruction: marker inverse kinematics, subject calibration, rigid objects, and the
reconstruction stage of one motion.
"""
