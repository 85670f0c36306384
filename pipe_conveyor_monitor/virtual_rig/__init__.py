"""The virtual rig: the study's DEM experiment (a column of spheres in the tube, the belt
sliding past it) on LAMMPS, to get a size-force curve where no rig or gauges exist yet.

LAMMPS (GPL-2.0) is run as a separate process from generated input files; nothing here
imports it.
"""
