"""Motion analysis: centre of mass, whole-body angular momentum and support contacts, and the
analysis stage of one motion.
"""
