"""Normal maps: height-to-normal baking, encoding and the OpenGL/DirectX conventions."""
