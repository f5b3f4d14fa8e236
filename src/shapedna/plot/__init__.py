"""Figures (matplotlib, headless): spectra, distance matrices, MDS maps, eigenfunctions."""

from .figures import plot_distance_matrix, plot_eigenfunction, plot_mds, plot_spectrum

__all__ = ["plot_distance_matrix", "plot_eigenfunction", "plot_mds", "plot_spectrum"]
