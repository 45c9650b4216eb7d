"""The MMM body model: definition and scaling, kinematics, the compiled chain, marker sets and
subject calibration.
"""
