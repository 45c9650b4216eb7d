"""Reconstruction: marker inverse kinematics, rigid objects, and the reconstruction stage of one
motion.
"""
