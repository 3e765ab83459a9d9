"""fingernail — 3-D fingertip force from fingernail imaging.

Two parts: :mod:`fingernail.acquisition` runs the (simulated) calibration rig and writes
``data/raw/``; the rest of the package is the analysis the Snakemake workflow calls.
"""

__version__ = "0.1.0"
