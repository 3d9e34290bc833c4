"""Image-based lighting: GGX-prefiltered specular, irradiance, spherical harmonics, BRDF table."""
