"""epifinger: leader-cell fingering of epithelial sheets."""
__version__ = "0.1.0"
