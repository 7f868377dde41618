"""Analysis of runs: impact lengths, shocks, motion figures, the collapse, plots.

Importing the package registers the measure kinds
(sphpetsc.analysis.measures.MEASURE_KINDS), each by its own module, in the
order impact (the default), shock, rebound, taylor; so the registry is full
whichever analysis module is imported first.
"""
from sphpetsc.analysis import lengths  # noqa: F401  (kind "impact")
from sphpetsc.analysis import shock  # noqa: F401  (kind "shock")
from sphpetsc.analysis import motion  # noqa: F401  (kinds "rebound", "taylor")
