"""Reading and writing: meshes, point sets and curves, images."""
