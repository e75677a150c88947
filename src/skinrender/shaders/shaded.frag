#version 330 core
// Every shade mode, chosen by one SHADE_* define. Output: linear, premultiplied RGBA.

uniform mat4 u_view;

in vec3 v_world_position;
in vec3 v_view_position;
in vec3 v_world_normal;
in vec3 v_view_normal;
in vec4 v_world_tangent;
in vec2 v_texcoord0;
in vec2 v_texcoord1;
in vec4 v_color;
in vec3 v_weights;
flat in uint v_joint;
#ifdef VERTEX_IRRADIANCE
in vec3 v_irradiance;  // irradiance.glsl's at the vertex normal
#ifdef DOUBLE_SIDED
in vec3 v_irradiance_back;  // ... and at its opposite
#endif
#endif

out vec4 f_color;

#include "include/material.glsl"
#include "include/lighting.glsl"
#include "include/tonemap.glsl"
#include "include/joint_colors.glsl"

// The scene is drawn upside down (targets.py), so window +y points down the image; derivatives
// towards the image's top keep the handedness of the frames built from them.
#define dFdy_up(value) (-dFdy(value))

// World-space shading normal, facing the viewer on double-sided back faces.
vec3 world_normal() {
#ifdef HAS_NORMALS
    vec3 n = normalize(v_world_normal);
#else
    // glTF: flat normals when the mesh has none.
    vec3 n = normalize(cross(dFdx(v_world_position), dFdy_up(v_world_position)));
#endif
#ifdef HAS_NORMAL_TEXTURE
    vec2 uv = slot_uv(NORMAL_TEXCOORD, u_normal_uv);
#ifdef HAS_TANGENTS
    vec3 t = normalize(v_world_tangent.xyz - n * dot(n, v_world_tangent.xyz));
    vec3 b = cross(n, t) * v_world_tangent.w;
#else
    // No tangents (only meshes without normals: the loader generates them otherwise): the frame
    // from screen-space derivatives. Solving dp = T du + B dv gives T * det and B * det; the
    // texture's +y is the image's up, i.e. -B, since glTF's v runs down the image.
    vec3 dp_dx = dFdx(v_world_position), dp_dy = dFdy_up(v_world_position);
    vec2 duv_dx = dFdx(uv), duv_dy = dFdy_up(uv);
    float det = duv_dx.x * duv_dy.y - duv_dy.x * duv_dx.y;
    vec3 t = (dp_dx * duv_dy.y - dp_dy * duv_dx.y) * sign(det);
    vec3 b = (dp_dx * duv_dy.x - dp_dy * duv_dx.x) * sign(det);
    float t_length = length(t), b_length = length(b);
    t = t_length > 0.0 ? t / t_length : vec3(1.0, 0.0, 0.0);
    b = b_length > 0.0 ? b / b_length : cross(n, t);
#endif
    vec3 tangent_normal = sample_slot(u_normal_texture, uv, NORMAL_MIRROR).xyz * 2.0 - 1.0;
    tangent_normal.xy *= u_normal_scale;
    n = normalize(mat3(t, b, n) * tangent_normal);
#endif
#ifdef DOUBLE_SIDED
    if (!gl_FrontFacing) {
        n = -n;
    }
#endif
    return n;
}

// View-space shading normal for the lit view. Without a normal map the vertex stage's rotated
// normal is used: rotating before or after the (linear) interpolation gives the same vector.
vec3 view_normal() {
#if defined(HAS_NORMALS) && !defined(HAS_NORMAL_TEXTURE)
    vec3 n = normalize(v_view_normal);
#ifdef DOUBLE_SIDED
    if (!gl_FrontFacing) {
        n = -n;
    }
#endif
    return n;
#else
    return normalize(mat3(u_view) * world_normal());
#endif
}

// The environment's diffuse light at the shading normal n (view space). Without a normal map it is
// looked up per vertex and interpolated (VERTEX_IRRADIANCE): irradiance is smooth over a triangle.
vec3 diffuse_irradiance(vec3 n) {
#if defined(VERTEX_IRRADIANCE) && defined(DOUBLE_SIDED)
    return gl_FrontFacing ? v_irradiance : v_irradiance_back;  // view_normal() turned n round
#elif defined(VERTEX_IRRADIANCE)
    return v_irradiance;
#else
    return environment_irradiance(n);
#endif
}

void main() {
    vec4 color = base_color();
#ifdef ALPHA_MASK
    if (color.a < u_alpha_cutoff) {
        discard;
    }
#endif
#ifndef ALPHA_BLEND
    color.a = 1.0;
#endif

#if defined(SHADE_LIT)
    vec3 n = view_normal();
    vec3 v = normalize(-v_view_position);
    vec2 mr = metallic_roughness();
    vec3 f0;
    float specular_weight;
    dielectric_specular(f0, specular_weight);
    // occlusion() scales the environment's (indirect) light only, never the key light.
    vec3 rgb = studio_lighting(n, v, color.rgb, mr.x, mr.y, f0, specular_weight, occlusion(), diffuse_irradiance(n));
#ifdef PUNCTUAL_LIGHTS
    rgb += punctual_lighting(v_view_position, n, v, color.rgb, mr.x, mr.y, f0, specular_weight);
#endif
    rgb += emissive();
#elif defined(SHADE_UNLIT)
    vec3 rgb = color.rgb;
#elif defined(SHADE_NORMALS)
    vec3 rgb = world_normal() * 0.5 + 0.5;
#elif defined(SHADE_WEIGHTS)
    vec3 rgb = v_weights;
#elif defined(SHADE_JOINTS)
    vec3 rgb = joint_color(v_joint);
#elif defined(SHADE_MASK)
    vec3 rgb = vec3(1.0);
    color.a = 1.0;
#else
#error "no SHADE_* define"
#endif
#ifdef FILM_LOOK
    rgb = film_look(rgb);  // lit view only, KHR_materials_unlit materials included
#endif
    f_color = vec4(rgb * color.a, color.a);
}
