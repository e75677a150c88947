#version 330 core
// The floor: lit by the studio key light and the environment's irradiance (lit) or flat (unlit),
// darkened where the shadow map says the key light is blocked, and faded into the background
// towards its edge. Lit: NO_KEY_LIGHT leaves the key (and so the shadow) out, PUNCTUAL_LIGHTS
// adds the file's lights (unshadowed).
// Output: linear, premultiplied RGBA, blended "over" the cleared background.

#include "include/lighting.glsl"
#include "include/tonemap.glsl"

uniform mat4 u_view;
uniform mat4 u_light_matrix;  // world -> shadow-map clip space
uniform sampler2DShadow u_shadow_map;

in vec3 v_world_position;
in vec2 v_disc;

out vec4 f_color;

const vec3 FLOOR_ALBEDO = vec3(0.36);
const float UNLIT_SHADOW = 0.45;  // brightness of full shadow in the unlit view
const float SHADOW_BIAS = 0.002;  // only the model is in the map, so a small bias is enough
const float PCF_SPREAD = 2.0;     // texels between taps of the 4x4 kernel (each tap is 2x2 filtered)
const float CATCHER_OPACITY = 0.6;  // SHADOW_CATCHER: alpha of full shadow

// Fraction of the key light that reaches this point: 16 filtered compares, a soft penumbra.
float key_visibility(vec3 world) {
    vec3 shadow = (u_light_matrix * vec4(world, 1.0)).xyz * 0.5 + 0.5;
    vec2 texel = PCF_SPREAD / vec2(textureSize(u_shadow_map, 0));
    float lit = 0.0;
    for (int y = 0; y < 4; ++y) {
        for (int x = 0; x < 4; ++x) {
            vec2 offset = (vec2(x, y) - 1.5) * texel;
            lit += texture(u_shadow_map, vec3(shadow.xy + offset, shadow.z - SHADOW_BIAS));
        }
    }
    return lit / 16.0;
}

void main() {
    float alpha = 1.0 - smoothstep(0.15, 1.0, length(v_disc));
    if (alpha <= 0.0) {
        discard;  // keep the corners of the square out of the depth buffer
    }
#if defined(NO_KEY_LIGHT)
    float visibility = 1.0;  // the shadow is the key light's
#else
    float visibility = key_visibility(v_world_position);
#endif
#ifdef SHADOW_CATCHER
    // Only the shadow, as black with alpha: over a transparent background it composites onto a
    // plate; over a colour it darkens it. Unshadowed floor is left out, depth included.
    float shadow = (1.0 - visibility) * alpha * CATCHER_OPACITY;
    if (shadow <= 1.0 / 1024.0) {
        discard;
    }
    f_color = vec4(0.0, 0.0, 0.0, shadow);
#elif defined(SHADE_LIT)
    vec3 n = mat3(u_view) * vec3(0.0, 1.0, 0.0);
#ifdef NO_KEY_LIGHT
    vec3 key = vec3(0.0);
#else
    vec3 key = KEY_RADIANCE * max(dot(n, KEY_DIRECTION), 0.0) * visibility;
#endif
    vec3 rgb = FLOOR_ALBEDO * (key / PI + environment_irradiance(n));
#ifdef PUNCTUAL_LIGHTS
    vec3 p = (u_view * vec4(v_world_position, 1.0)).xyz;
    rgb += punctual_lighting(p, n, normalize(-p), FLOOR_ALBEDO, 0.0, 1.0, vec3(0.0), 0.0);  // Lambert, as the key
#endif
#ifdef FILM_LOOK
    rgb = film_look(rgb);
#endif
    f_color = vec4(rgb * alpha, alpha);
#else
    vec3 rgb = FLOOR_ALBEDO * mix(UNLIT_SHADOW, 1.0, visibility);
    f_color = vec4(rgb * alpha, alpha);
#endif
}
