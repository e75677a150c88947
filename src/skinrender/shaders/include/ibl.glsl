// Image-based light, split sum (renderer/prefilter.py makes the data, renderer/ibl.py binds it):
// diffuse from the irradiance cube map (irradiance.glsl), specular from the environment
// prefiltered by GGX roughness and the BRDF lookup table. Directions arrive in view space and
// are turned into the environment's frame (world, rotated by the environment rotation) by one matrix.

#include "include/irradiance.glsl"

const float IBL_PI = 3.14159265358979;

#ifdef CONSTANT_ROUGHNESS
// One roughness for the whole draw (no metallic-roughness texture): its reflection prefiltered for
// exactly that roughness, one level of a cube map (ibl.py); no mip blend and no trigonometry per pixel.
uniform samplerCube u_environment;

vec3 environment_radiance(vec3 r, float roughness) {
    return u_environment_intensity * textureLod(u_environment, u_environment_from_view * r, 0.0).rgb;
}
#else
uniform sampler2D u_environment;        // equirect mip chain, level k for roughness k / max_lod
uniform float u_environment_max_lod;

// Equirect coordinates of a unit direction in the environment's frame: u = 0.5 looks along -z,
// v = 0 is straight up (environment.py). atan(0, 0) is undefined, hence the pole guard.
vec2 equirect_uv(vec3 d) {
    float phi = abs(d.x) + abs(d.z) > 1e-6 ? atan(d.x, -d.z) : 0.0;
    return vec2(0.5 + phi * (0.5 / IBL_PI), acos(clamp(d.y, -1.0, 1.0)) * (1.0 / IBL_PI));
}

// Prefiltered radiance arriving along reflection direction r (view space) for a roughness.
vec3 environment_radiance(vec3 r, float roughness) {
    vec2 uv = equirect_uv(u_environment_from_view * r);
    return u_environment_intensity * textureLod(u_environment, uv, roughness * u_environment_max_lod).rgb;
}
#endif

// The split sum's second factor: single-scattering reflectance = F0 * x + y (environment_fresnel's input).
#ifdef CONSTANT_ROUGHNESS
// The table's row for the draw's roughness (ibl.py), filtered here as the texture unit would:
// linear between column centres, clamped at the ends. Cheaper than a texture fetch on llvmpipe.
uniform vec2 u_brdf_row[BRDF_COLUMNS];

vec2 environment_brdf(float n_dot_v, float roughness) {
    float x = clamp(n_dot_v * float(BRDF_COLUMNS) - 0.5, 0.0, float(BRDF_COLUMNS - 1));
    int i = min(int(x), BRDF_COLUMNS - 2);
    return mix(u_brdf_row[i], u_brdf_row[i + 1], x - float(i));
}
#else
uniform sampler2D u_brdf_lut;           // (n.v, roughness) -> (scale, bias) of F0

vec2 environment_brdf(float n_dot_v, float roughness) {
    return texture(u_brdf_lut, vec2(n_dot_v, roughness)).rg;
}
#endif

// The split sum's reflectance as the Khronos sample viewer's getIBLGGXFresnel (Fdez-Aguera 2019):
// the roughness-dependent Fresnel, whose grazing limit max(1 - roughness, f0) fades with roughness,
// plus the multiple-scattering energy the single-scattering table misses (a white metal at roughness
// 1 reflects all its light, not the table's single-bounce albedo). brdf: environment_brdf's (x, y).
vec3 environment_fresnel(float n_dot_v, float roughness, vec3 f0, float specular_weight, vec2 brdf) {
    vec3 grazing = max(vec3(1.0 - roughness), f0) - f0;
    vec3 single = specular_weight * ((f0 + grazing * pow(1.0 - n_dot_v, 5.0)) * brdf.x + brdf.y);
    float missing = 1.0 - (brdf.x + brdf.y);
    vec3 average = specular_weight * (f0 + (1.0 - f0) / 21.0);
    return single + missing * single * average / (1.0 - average * missing);
}
