"""Cube maps: projections to and from faces, sampling, the exact area filter, layouts,
edge/corner topology, seams."""
