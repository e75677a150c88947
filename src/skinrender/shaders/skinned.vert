#version 330 core
// The one vertex stage: morph, skin (or place a rigid mesh), project. Transform feedback reads
// v_world_position from this same program, so the positions it returns are the ones rendered.

#include "include/skinning.glsl"
#include "include/weights_view.glsl"
#ifdef VERTEX_IRRADIANCE
#include "include/irradiance.glsl"
#endif

uniform mat4 u_view;
uniform mat4 u_projection;

in vec3 a_position;
#ifdef HAS_NORMALS
in vec3 a_normal;
#endif
#ifdef HAS_TANGENTS
in vec4 a_tangent;
#endif
#ifdef HAS_TEXCOORD_0
in vec2 a_texcoord0;
#endif
#ifdef HAS_TEXCOORD_1
in vec2 a_texcoord1;
#endif
#ifdef HAS_COLOR_0
in vec4 a_color0;
#endif

out vec3 v_world_position;
out vec3 v_view_position;
out vec3 v_world_normal;
out vec3 v_view_normal;  // lit view: rotated here once, not per fragment
out vec4 v_world_tangent;
out vec2 v_texcoord0;
out vec2 v_texcoord1;
out vec4 v_color;
out vec3 v_weights;  // the weights view's colour (weights_view.glsl)
flat out uint v_joint;
#ifdef VERTEX_IRRADIANCE
out vec3 v_irradiance;  // the lit view's environment irradiance, for shaded.frag
#ifdef DOUBLE_SIDED
out vec3 v_irradiance_back;  // ... of the back face, whose shading normal is -n
#endif
#endif

void main() {
    vec3 position = a_position;
#ifdef HAS_NORMALS
    vec3 normal = a_normal;
#else
    vec3 normal = vec3(0.0, 0.0, 1.0);  // unused: the fragment stage derives a flat normal
#endif
#ifdef USE_MORPHING
    apply_morph_targets(position, normal);
#endif
    mat4 model = model_matrix();
    mat3 to_world_normal = normal_matrix(model);
    vec4 world = model * vec4(position, 1.0);
    v_world_position = world.xyz / world.w;
    v_world_normal = to_world_normal * normal;
#ifdef HAS_TANGENTS
    // A mirroring transform reverses cross(normal, tangent), so the handedness flips with it.
    float mirrored = determinant(mat3(model)) < 0.0 ? -1.0 : 1.0;
    v_world_tangent = vec4(mat3(model) * a_tangent.xyz, a_tangent.w * mirrored);
#else
    v_world_tangent = vec4(0.0);
#endif
#ifdef HAS_TEXCOORD_0
    v_texcoord0 = a_texcoord0;
#else
    v_texcoord0 = vec2(0.0);
#endif
#ifdef HAS_TEXCOORD_1
    v_texcoord1 = a_texcoord1;
#else
    v_texcoord1 = vec2(0.0);
#endif
#ifdef HAS_COLOR_0
    v_color = a_color0;
#else
    v_color = vec4(1.0);
#endif
#ifdef SHADE_WEIGHTS
    v_weights = weights_color();
#else
    v_weights = vec3(0.0);
#endif
#ifdef USE_SKINNING
    v_joint = dominant_joint();
#else
    v_joint = 0u;
#endif
    vec4 view = u_view * world;
    v_view_position = view.xyz;
    v_view_normal = mat3(u_view) * v_world_normal;
#ifdef VERTEX_IRRADIANCE
    vec3 n = normalize(v_view_normal);
    v_irradiance = environment_irradiance(n);
#ifdef DOUBLE_SIDED
    v_irradiance_back = environment_irradiance(-n);
#endif
#endif
    gl_Position = u_projection * view;
}
