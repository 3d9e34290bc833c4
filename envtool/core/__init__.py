"""Pure array core: ndarray in, ndarray out. Imports numpy and colour-science only."""
