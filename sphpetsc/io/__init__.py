"""Output: HDF5 snapshots, the XDMF index for ParaView, VTU, the probe CSV."""
