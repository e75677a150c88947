// Joint palette, morph targets and linear-blend skinning, shared by rendering and transform feedback.
//
// u_matrices: RGBA32F, one mat4 = 4 consecutive texels (its columns), rows wrapped at the texture
// width, so the joint count is limited by texture size, not by uniform space.

uniform sampler2D u_matrices;
uniform int u_matrix_offset;  // first matrix of this draw, in matrices (not texels)

vec4 fetch_texel(sampler2D tex, int index) {
    int width = textureSize(tex, 0).x;
    return texelFetch(tex, ivec2(index % width, index / width), 0);
}

// The palette width is a multiple of 4 (renderer.py), so a matrix never straddles two rows:
// one index-to-texel division per matrix rather than one per column.
mat4 fetch_matrix(int matrix_index) {
    int texel = (u_matrix_offset + matrix_index) * 4;
    int width = textureSize(u_matrices, 0).x;
    ivec2 first = ivec2(texel % width, texel / width);
    return mat4(
        texelFetch(u_matrices, first, 0),
        texelFetch(u_matrices, first + ivec2(1, 0), 0),
        texelFetch(u_matrices, first + ivec2(2, 0), 0),
        texelFetch(u_matrices, first + ivec2(3, 0), 0)
    );
}

// Cofactor of the upper 3x3, signed by its determinant: the inverse-transpose up to a positive
// scale, so normals stay perpendicular under non-uniform scale and keep their side when mirrored.
mat3 normal_matrix(mat4 m) {
    vec3 c0 = m[0].xyz, c1 = m[1].xyz, c2 = m[2].xyz;
    mat3 cofactor = mat3(cross(c1, c2), cross(c2, c0), cross(c0, c1));
    return dot(c0, cross(c1, c2)) < 0.0 ? -cofactor : cofactor;
}

#ifdef USE_MORPHING
// u_morph_deltas: RGBA32F, texel (t * V + v) * MORPH_STRIDE holds the position delta of vertex v
// in target t, the next texel its normal delta when HAS_MORPH_NORMALS.
// u_morph_weights: R32F, this frame's weights of every draw, this draw's from u_morph_weight_offset.
uniform sampler2D u_morph_deltas;
uniform sampler2D u_morph_weights;
uniform int u_morph_weight_offset;
uniform int u_morph_target_count;
uniform int u_vertex_count;

#ifdef HAS_MORPH_NORMALS
#define MORPH_STRIDE 2
#else
#define MORPH_STRIDE 1
#endif

void apply_morph_targets(inout vec3 position, inout vec3 normal) {
    for (int t = 0; t < u_morph_target_count; ++t) {
        float weight = fetch_texel(u_morph_weights, u_morph_weight_offset + t).r;
        if (weight == 0.0) {
            continue;
        }
        int texel = (t * u_vertex_count + gl_VertexID) * MORPH_STRIDE;
        position += weight * fetch_texel(u_morph_deltas, texel).xyz;
#ifdef HAS_MORPH_NORMALS
        normal += weight * fetch_texel(u_morph_deltas, texel + 1).xyz;
#endif
    }
}
#endif

#ifdef USE_SKINNING
in uvec4 a_joints0;
in vec4 a_weights0;
#if JOINT_INFLUENCES == 8
in uvec4 a_joints1;
in vec4 a_weights1;
#endif

// The weighted sum of this vertex's joint matrices. glTF: a skinned mesh ignores the transform
// of the node it is attached to, so the joint matrices (world @ inverseBind) are the whole
// model-to-world transform and no node matrix is applied on top.
mat4 model_matrix() {
    mat4 blended = a_weights0.x * fetch_matrix(int(a_joints0.x))
                 + a_weights0.y * fetch_matrix(int(a_joints0.y))
                 + a_weights0.z * fetch_matrix(int(a_joints0.z))
                 + a_weights0.w * fetch_matrix(int(a_joints0.w));
#if JOINT_INFLUENCES == 8
    blended += a_weights1.x * fetch_matrix(int(a_joints1.x))
             + a_weights1.y * fetch_matrix(int(a_joints1.y))
             + a_weights1.z * fetch_matrix(int(a_joints1.z))
             + a_weights1.w * fetch_matrix(int(a_joints1.w));
#endif
    return blended;
}

// Index of the joint with the largest weight, for the "joints" debug view.
uint dominant_joint() {
    uint best = a_joints0.x;
    float best_weight = a_weights0.x;
    for (int i = 1; i < 4; ++i) {
        if (a_weights0[i] > best_weight) { best = a_joints0[i]; best_weight = a_weights0[i]; }
    }
#if JOINT_INFLUENCES == 8
    for (int i = 0; i < 4; ++i) {
        if (a_weights1[i] > best_weight) { best = a_joints1[i]; best_weight = a_weights1[i]; }
    }
#endif
    return best;
}
#else
// A rigid mesh: its one model matrix is the first matrix of the draw.
mat4 model_matrix() {
    return fetch_matrix(0);
}
#endif
