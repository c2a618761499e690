"""Statistics of natural human motion (thesis chapter 4): pure NumPy/SciPy/scikit-learn, no bpy.

- :mod:`.corpus`: clips of a CMU-style folder and their 42-D pose vectors (Table 4.1 order).
- :mod:`.behaviours`: behaviour subsets (walk, run, jump, dance, ...) from the CMU index descriptions.
- :mod:`.joint_stats`: limits, percentiles, Gaussian fits and log-density histograms (§4.2).
- :mod:`.twist_swing`: range of motion as twist about the bone axis and 2-D swing (§4.2).
- :mod:`.pca`: mean pose, eigenposes, variance explained, symmetry, compression (§4.3).
- :mod:`.synergies`: mutual-information matrix and normalized-cut groups (§4.4).
- :mod:`.compression`: PCA compression in five representations, errors in virtual-marker space (Fig. 4.11).
- :mod:`.summary_images`: summary images by a NumPy capsule rasteriser (§4.5).
- :mod:`.figures`, :mod:`.png`, :mod:`.report`, :mod:`.thesis_tables`: PNG figures, the Markdown report and
  the thesis's numbers it is compared with; :mod:`.analysis` runs it all (``python -m naturalness_addon stats``).
"""
