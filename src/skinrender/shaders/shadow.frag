#version 330 core
// Depth only: the shadow-map pass draws the skinned meshes from the key light with skinned.vert.

void main() {
}
