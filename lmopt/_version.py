"""The version of lmopt, below every package so that any module may name it."""

__version__ = "0.1.0"
