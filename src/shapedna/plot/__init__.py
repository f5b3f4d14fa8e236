"""Figures (matplotlib, headless): spectra, distance matrices, MDS maps, eigenfunctions."""

from ._backend import check_figure_path
from .eigenfunction import eigenfunction_figure, plot_eigenfunction
from .figures import mds_figure, plot_distance_matrix, plot_mds, plot_spectrum
from .labels import display_name, short_names

__all__ = [
    "check_figure_path",
    "display_name",
    "eigenfunction_figure",
    "mds_figure",
    "plot_distance_matrix",
    "plot_eigenfunction",
    "plot_mds",
    "plot_spectrum",
    "short_names",
]
