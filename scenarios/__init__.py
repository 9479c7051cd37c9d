"""Scenario drivers reproducing Zhao & Hu (2004), Figs. 4-13, through the FMU (see README)."""
