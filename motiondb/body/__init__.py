"""The MMM body model: definition and scaling, kinematics, the compiled chain, and marker sets
on the model.
"""
