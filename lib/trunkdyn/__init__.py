"""trunkdyn: dynamics of trunk flexion-extension, a reproducible research compendium.

Subpackages
-----------
io          readers and writers (sensor export of Appendix B, C3D, series files)
kinematics  rotations -> lumbar Euler angles -> filtered cycles -> x(t)
stability   delay embedding, AMI delay, false nearest neighbours, Rosenstein lambda_max
stats       repeated-measures ANOVA and post-hoc comparisons (Chapter 3)
synth       synthetic cohorts with known ground truth (labelled synthetic)
pipeline    stage functions called by the ``trunkdyn`` command line and DVC
"""

__version__ = "0.1.0"
