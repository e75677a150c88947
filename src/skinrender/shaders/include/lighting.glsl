// Studio lighting in view space: a key light, a fill light and an ambient term, so any model
// looks like a turntable shot whatever the camera. Lambert diffuse plus a GGX specular lobe.

const float PI = 3.14159265358979;
const vec3 KEY_DIRECTION = normalize(vec3(0.5, 0.6, 0.6));     // towards the light, view space
const vec3 KEY_RADIANCE = vec3(2.6, 2.5, 2.35);
const vec3 FILL_DIRECTION = normalize(vec3(-0.7, 0.1, 0.4));
const vec3 FILL_RADIANCE = vec3(0.55, 0.6, 0.7);
const vec3 AMBIENT = vec3(0.18, 0.19, 0.21);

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

// No early return for lights behind the surface: every term is scaled by n_dot_l = 0 there
// anyway, and a per-fragment branch costs more than it saves on SIMD (llvmpipe) and GPUs alike.
vec3 light_contribution(vec3 n, vec3 v, vec3 l, vec3 radiance, vec3 diffuse, vec3 f0, float alpha) {
    float n_dot_l = max(dot(n, l), 0.0);
    vec3 h = normalize(l + v);
    float n_dot_v = max(dot(n, v), 1e-4);
    float x = 1.0 - max(dot(v, h), 0.0);
    float x2 = x * x;
    vec3 fresnel = f0 + (1.0 - f0) * (x2 * x2 * x);  // Schlick: pow(x, 5) as multiplies
    vec3 specular = fresnel * ggx_distribution(max(dot(n, h), 0.0), alpha)
                  * smith_visibility(n_dot_v, n_dot_l, alpha);
    return ((1.0 - fresnel) * diffuse / PI + specular) * radiance * n_dot_l;
}

// n and v in view space, unit length; v points from the surface to the camera.
vec3 studio_lighting(vec3 n, vec3 v, vec3 base_color, float metallic, float roughness) {
    float alpha = max(roughness * roughness, 0.002);
    vec3 diffuse = base_color * (1.0 - metallic);
    vec3 f0 = mix(vec3(0.04), base_color, metallic);
    vec3 color = light_contribution(n, v, KEY_DIRECTION, KEY_RADIANCE, diffuse, f0, alpha)
               + light_contribution(n, v, FILL_DIRECTION, FILL_RADIANCE, diffuse, f0, alpha);
    // Ambient: diffuse plus a rough stand-in for the environment's specular reflection.
    return color + AMBIENT * (diffuse + f0 * (1.0 - 0.5 * roughness));
}
