// The environment's diffuse light from its irradiance cube map (renderer/prefilter.py integrates it
// from the map), shared by the fragment stages and, where the shading normal is the interpolated
// vertex normal (VERTEX_IRRADIANCE: lit, mesh normals, no normal map), the vertex stage. Directions
// arrive in view space and are turned into the environment's frame by one matrix.

uniform samplerCube u_irradiance;       // E(n) / pi, filtered seamlessly across faces
uniform mat3 u_environment_from_view;
uniform float u_environment_intensity;

// Outgoing radiance of a white Lambert surface with normal n (view space): E(n) / pi.
vec3 environment_irradiance(vec3 n) {
    return u_environment_intensity * textureLod(u_irradiance, u_environment_from_view * n, 0.0).rgb;
}
