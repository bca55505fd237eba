#version 450
// Camera pass, refraction: the faces of the water's box (`water_box`) that face the eye,
// so that the refraction runs only at pixels whose eye ray may meet the water (the
// surface step meets it within that box). The deck around a pool no longer pays for a
// shader that lavapipe runs in full for every group of fragments, discarded or not.
// Where the eye is inside the box, or a corner lies behind the near plane, one triangle
// covers the target instead (vertices 0-2). pc.indices.x: 1 while ripples run.
#include "common.glsl"

// The two triangles of a face, as corners (u, v) of its square.
const uvec2 QUAD[6] = uvec2[](uvec2(0, 0), uvec2(1, 0), uvec2(1, 1), uvec2(0, 0), uvec2(1, 1), uvec2(0, 1));
// Zero area: a triangle of such vertices covers no pixel.
const vec4 NO_PIXEL = vec4(0.0, 0.0, 0.5, 1.0);

void main() {
    vec3 lower, upper;
    water_box(pc.indices.x != 0u, lower, upper);
    // A millimetre (and a ten-thousandth of the box) more, so that rounding between the
    // rasteriser's coverage and the surface step's ray leaves out no pixel whose ray
    // meets the water; the pixels this adds find no water and are discarded.
    vec3 extent = upper - lower;
    float pad = 1e-3 + 1e-4 * max(max(extent.x, extent.y), extent.z);
    lower -= pad;
    upper += pad;
    vec3 eye = frame.eye.xyz;
    bool whole = all(greaterThan(eye, lower)) && all(lessThan(eye, upper));
    for (int i = 0; i < 8; ++i) {
        vec3 corner = mix(lower, upper, vec3(i & 1, (i >> 1) & 1, (i >> 2) & 1));
        vec4 clip = frame.view_proj * vec4(corner, 1.0);
        whole = whole || clip.w <= 0.0 || clip.z < 0.0;
    }
    int index = gl_VertexIndex;
    if (whole) {
        vec2 uv = vec2((index << 1) & 2, index & 2);
        gl_Position = index < 3 ? vec4(2.0 * uv - 1.0, 0.5, 1.0) : NO_PIXEL;
        return;
    }
    // Face f lies across axis f / 2, at the box's upper side for odd f; it faces the eye
    // where the eye lies beyond it. The faces facing the eye of a convex box cover its
    // outline once.
    int axis = index / 12;
    bool upper_side = ((index / 6) & 1) != 0;
    float at = upper_side ? upper[axis] : lower[axis];
    bool facing = upper_side ? eye[axis] > at : eye[axis] < at;
    uvec2 q = QUAD[index % 6];
    int u = (axis + 1) % 3, v = (axis + 2) % 3;
    vec3 p;
    p[axis] = at;
    p[u] = q.x == 0u ? lower[u] : upper[u];
    p[v] = q.y == 0u ? lower[v] : upper[v];
    vec4 clip = frame.view_proj * vec4(p, 1.0);
    // Within the depth range wherever it lies: the depth test compares the water's depth,
    // which the fragment shader writes.
    clip.z = 0.5 * clip.w;
    gl_Position = facing ? clip : NO_PIXEL;
}
