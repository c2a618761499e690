"""Pure: the 151-D per-frame features of thesis §3.1, the 26 feature groups of Fig. 3.1 and a NumPy PCA."""
