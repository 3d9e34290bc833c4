"""The deterministic software renderer: cameras, mirror spheres, rasteriser, shading, sheets."""
