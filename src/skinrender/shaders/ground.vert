#version 330 core
// The floor: a square of half-size u_floor.w at height u_floor.y around (u_floor.x, u_floor.z),
// four vertices from gl_VertexID (triangle strip), no vertex buffer.

uniform mat4 u_view;
uniform mat4 u_projection;
uniform vec4 u_floor;  // centre x, height, centre z, radius of the disc

out vec3 v_world_position;
out vec2 v_disc;  // position on the disc, unit radius at its edge

void main() {
    v_disc = vec2(float(gl_VertexID & 1), float(gl_VertexID >> 1)) * 2.0 - 1.0;
    v_world_position = vec3(u_floor.x + v_disc.x * u_floor.w, u_floor.y, u_floor.z + v_disc.y * u_floor.w);
    gl_Position = u_projection * (u_view * vec4(v_world_position, 1.0));
}
