// Studio lighting in view space: the key light (fixed relative to the camera, it casts the
// ground shadow; NO_KEY_LIGHT turns it off) plus the image-based light of the environment
// (ibl.glsl). Lambert diffuse plus a GGX specular lobe for the key; the split sum for the
// environment. PUNCTUAL_LIGHTS (the arrays' length): the file's KHR_lights_punctual lights too,
// with the key's BRDF (punctual_lighting).

#include "include/ibl.glsl"

const float PI = 3.14159265358979;
const vec3 KEY_DIRECTION = normalize(vec3(0.5, 0.6, 0.6));     // towards the light, view space
const vec3 KEY_RADIANCE = vec3(2.2, 2.12, 2.0);

float ggx_distribution(float n_dot_h, float alpha) {
    float a2 = alpha * alpha;
    float d = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0;
    return a2 / (PI * d * d);
}

float smith_visibility(float n_dot_v, float n_dot_l, float alpha) {
    // Height-correlated Smith-GGX visibility, the fast approximation used by Filament.
    float gv = n_dot_l * (n_dot_v * (1.0 - alpha) + alpha);
    float gl = n_dot_v * (n_dot_l * (1.0 - alpha) + alpha);
    return 0.5 / max(gv + gl, 1e-5);
}

// The BRDF of glTF's metallic-roughness model as the Khronos sample viewer evaluates it: a
// dielectric (Lambert diffuse under a GGX lobe, mixed by Fresnel from f0 to f90 = specular_weight,
// KHR_materials_specular / _ior) mixed with a metal (GGX tinted by the base colour) by metallic.
// No early return for lights behind the surface: every term is scaled by n_dot_l = 0 there
// anyway, and a per-fragment branch costs more than it saves on SIMD (llvmpipe) and GPUs alike.
vec3 light_contribution(vec3 n, vec3 v, vec3 l, vec3 radiance, vec3 base_color, float metallic, vec3 f0,
                        float specular_weight, float alpha) {
    float n_dot_l = max(dot(n, l), 0.0);
    vec3 h = normalize(l + v);
    float n_dot_v = max(dot(n, v), 1e-4);
    float x = 1.0 - max(dot(v, h), 0.0);
    float x2 = x * x;
    float schlick = x2 * x2 * x;  // pow(x, 5) as multiplies
    float specular = ggx_distribution(max(dot(n, h), 0.0), alpha) * smith_visibility(n_dot_v, n_dot_l, alpha);
    vec3 dielectric_fresnel = specular_weight * (f0 + (1.0 - f0) * schlick);
    vec3 metal_fresnel = base_color + (1.0 - base_color) * schlick;
    vec3 dielectric = mix(base_color / PI, vec3(specular), dielectric_fresnel);
    return mix(dielectric, metal_fresnel * specular, metallic) * radiance * n_dot_l;
}

// n and v in view space, unit length; v points from the surface to the camera. f0 and
// specular_weight: the dielectric reflectance (0.04 and 1 by default, KHR_materials_specular /
// _ior). The environment's light follows the Khronos sample viewer's split sum: a dielectric
// mixes irradiance-lit diffuse and the prefiltered reflection by its directional Fresnel, a metal
// tints the reflection (both environment_fresnel's, multiple scattering included); occlusion
// (1 = open) darkens that indirect light only, never the key.
// irradiance: environment_irradiance(n), or the vertex stage's where it gave it.
vec3 studio_lighting(vec3 n, vec3 v, vec3 base_color, float metallic, float roughness, vec3 f0,
                     float specular_weight, float occlusion, vec3 irradiance) {
    float alpha = max(roughness * roughness, 0.002);
#ifdef NO_KEY_LIGHT
    vec3 direct = vec3(0.0);
#else
    vec3 direct = light_contribution(n, v, KEY_DIRECTION, KEY_RADIANCE, base_color, metallic, f0, specular_weight,
                                     alpha);
#endif
    float n_dot_v = max(dot(n, v), 0.0);
    vec2 brdf = environment_brdf(n_dot_v, roughness);
    vec3 reflection = environment_radiance(reflect(-v, n), roughness);
    vec3 dielectric = mix(base_color * irradiance, reflection,
                          environment_fresnel(n_dot_v, roughness, f0, specular_weight, brdf));
    vec3 metal = reflection * environment_fresnel(n_dot_v, roughness, base_color, 1.0, brdf);
    return direct + occlusion * mix(dielectric, metal, metallic);
}

#ifdef PUNCTUAL_LIGHTS
// The file's lights in view space (renderer/punctual.py packs them).
uniform int u_light_count;
uniform vec4 u_light_position[PUNCTUAL_LIGHTS];   // xyz; w = 1 for a position, 0 for directional
uniform vec4 u_light_direction[PUNCTUAL_LIGHTS];  // xyz: the way the light travels; w = 1 / range, 0 for none
uniform vec3 u_light_color[PUNCTUAL_LIGHTS];      // colour x intensity (candela, or lux for directional)
uniform vec2 u_light_cone[PUNCTUAL_LIGHTS];       // spot: angular scale and offset; others 0 and 1

// The light of every punctual light at view-space point p, KHR_lights_punctual's falloff: range
// attenuation clamp(1 - (d / range)^4, 0, 1) / d^2 (1 / d^2 without a range) for point and spot
// lights, the spot's angular attenuation clamp(cos * scale + offset, 0, 1)^2.
vec3 punctual_lighting(vec3 p, vec3 n, vec3 v, vec3 base_color, float metallic, float roughness, vec3 f0,
                       float specular_weight) {
    float alpha = max(roughness * roughness, 0.002);
    vec3 sum = vec3(0.0);
    for (int i = 0; i < u_light_count; ++i) {
        vec4 position = u_light_position[i];
        vec4 direction = u_light_direction[i];
        vec3 to_light = position.w > 0.5 ? position.xyz - p : -direction.xyz;
        float d2 = max(dot(to_light, to_light), 1e-12);
        vec3 l = to_light * inversesqrt(d2);
        float attenuation = 1.0;
        if (position.w > 0.5) {
            float q = d2 * direction.w * direction.w;  // (d / range)^2
            attenuation = clamp(1.0 - q * q, 0.0, 1.0) / d2;
        }
        float angular = clamp(dot(direction.xyz, -l) * u_light_cone[i].x + u_light_cone[i].y, 0.0, 1.0);
        vec3 radiance = u_light_color[i] * (attenuation * angular * angular);
        sum += light_contribution(n, v, l, radiance, base_color, metallic, f0, specular_weight, alpha);
    }
    return sum;
}
#endif
