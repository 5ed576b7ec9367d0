"""Figures (matplotlib): the shared style, tracking runs, consensus runs, comparisons.

Computing lives in :mod:`swingleg_pin.experiments`; these modules only draw.
"""
