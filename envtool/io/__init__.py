"""I/O layer: files to float32 ``(H, W, C)`` arrays and meshes, and back."""
