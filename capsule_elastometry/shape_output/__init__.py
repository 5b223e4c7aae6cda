"""Solved shapes as records, text reports, HDF5 files and figures.

- `records`: the table of scalar outputs with their units (`SCALARS`), the JSON
  record of a solution and the terminal summaries;
- `hdf5`: a self-describing HDF5 file of solutions (contours with units);
- `figures`: r-z profiles with the interface line and a zoom on the rim.
"""
