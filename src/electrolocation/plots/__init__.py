"""Figures. Nothing in the numerics imports this package.

Every function returns a :class:`matplotlib.figure.Figure` built without pyplot (no global
state, no display needed); callers save or show it.
"""
