#version 450
// Interactive ripples: a damped 2D wave equation on a height field with one value per
// water vertex. Without APPLY: one step from the current field (pc.x: 0 = ripple_a,
// 1 = ripple_b) into the other, which holds the previous field, plus an optional
// Gaussian impulse (pc.y = 1) at world (uintBitsToFloat(pc.z), uintBitsToFloat(pc.w)).
// With APPLY: adds the field pc.x (within RIPPLE_HEIGHT) to the water vertices' heights
// and tilts their normals by its slope.
#define WRITES_WATER_VERTICES
#define WRITES_RIPPLES
#include "common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

// Wave speed squared in cells per step (stable below 0.5) and damping per step.
const float C2 = 0.3;
const float DAMPING = 0.985;
// The impulse: radius (metres, at least two cells) and height.
const float RADIUS = 0.1;
const float DEPTH = -0.05;

uint grid() { return uint(sqrt(float(ripple_a.length())) + 0.5); }

float field(uint which, ivec2 p, int g) {
    p = clamp(p, ivec2(0), ivec2(g - 1));
    uint i = uint(p.y * g + p.x);
    return which == 0u ? ripple_a[i] : ripple_b[i];
}

void main() {
    int g = int(grid());
    ivec2 c = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(c, ivec2(g)))) return;
    uint i = uint(c.y * g + c.x);
    uint cur = pc.indices.x;
    // The water spans [-size / 2, size / 2] on x and z: its first vertex is the corner.
    vec2 size = -2.0 * water_vertices[0].xz;
    vec2 cell = size / float(g - 1);
#ifndef APPLY
    float h = field(cur, c, g);
    float prev = cur == 0u ? ripple_b[i] : ripple_a[i];
    float lap = field(cur, c + ivec2(1, 0), g) + field(cur, c - ivec2(1, 0), g)
        + field(cur, c + ivec2(0, 1), g) + field(cur, c - ivec2(0, 1), g) - 4.0 * h;
    float next = (2.0 * h - prev + C2 * lap) * DAMPING;
    if (pc.indices.y != 0u) {
        vec2 at = vec2(uintBitsToFloat(pc.indices.z), uintBitsToFloat(pc.indices.w));
        vec2 p = (vec2(c) / float(g - 1) - 0.5) * size;
        vec2 d = (p - at) / max(RADIUS, 2.0 * max(cell.x, cell.y));
        next += DEPTH * exp(-dot(d, d));
    }
    if (cur == 0u) {
        ripple_b[i] = next;
    } else {
        ripple_a[i] = next;
    }
#else
    // Within the heights the camera pass walks (`water_surface.comp`).
    float h = clamp(field(cur, c, g), -RIPPLE_HEIGHT, RIPPLE_HEIGHT);
    float hx = (field(cur, c + ivec2(1, 0), g) - field(cur, c - ivec2(1, 0), g)) / (2.0 * cell.x);
    float hz = (field(cur, c + ivec2(0, 1), g) - field(cur, c - ivec2(0, 1), g)) / (2.0 * cell.y);
    vec4 p = water_vertices[2u * i];
    vec4 n = water_vertices[2u * i + 1u];
    // The analytic normal is (-dh/dx, 1, -dh/dz) normalised: add the ripple's slope.
    vec3 tilt = vec3(n.x / n.y - hx, 1.0, n.z / n.y - hz);
    water_vertices[2u * i] = vec4(p.x, p.y + h, p.z, p.w);
    // w: whether the sun reaches the vertex (the analytic surface's crest shadows).
    water_vertices[2u * i + 1u] = vec4(normalize(tilt), n.w);
#endif
}
