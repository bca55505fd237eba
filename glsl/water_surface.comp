#version 450
// Camera pass, first step: the water surface the eye sees at each pixel, for the
// refraction (`water.frag`) to read: its world position and, in w, its depth in the
// depth buffer's terms (0 where no water is seen), and its normal.
//
// The eye ray through the pixel's centre is met with the water mesh itself, its grid of
// cells (two triangles each) walked front to back across the heights the water may
// reach: the point, normal and depth that rasterising the mesh interpolates there, for
// the cost of the few cells the ray crosses, where a rasteriser sets up every triangle
// (lavapipe: about a third of a microsecond each, 32 768 at the default grid; 131 072
// at grid 256), whatever the output's size. pc.indices.x: 1 while ripples run (their
// heights reach RIPPLE_HEIGHT beyond the waves').
#include "common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = BINDING_WATER_SURFACE, rgba32f) uniform writeonly image2D water_surface[2];

vec3 vertex_position(uint v) { return water_vertices[2u * v].xyz; }
vec3 vertex_normal(uint v) { return water_vertices[2u * v + 1u].xyz; }

// Distance along d from e to triangle (p0, p1, p2), or -1; the barycentric weights of
// p1 and p2 in w.
float triangle_hit(vec3 e, vec3 d, vec3 p0, vec3 p1, vec3 p2, out vec2 w) {
    vec3 e1 = p1 - p0, e2 = p2 - p0;
    vec3 h = cross(d, e2);
    float det = dot(e1, h);
    w = vec2(0.0);
    if (abs(det) < 1e-20) return -1.0;
    vec3 q = e - p0;
    float u = dot(q, h) / det;
    vec3 c = cross(q, e1);
    float v = dot(d, c) / det;
    if (u < 0.0 || v < 0.0 || u + v > 1.0) return -1.0;
    w = vec2(u, v);
    return dot(e2, c) / det;
}

// Where the eye ray through `pixel` first meets the water mesh, or false.
bool meet_water(ivec2 pixel, out vec3 world, out vec3 world_normal, out float depth) {
    world = vec3(0.0);
    world_normal = vec3(0.0, 1.0, 0.0);
    depth = 0.0;
    vec2 ndc = 2.0 * (vec2(pixel) + 0.5) / frame.reflection.zw - 1.0;
    vec4 near = frame.inverse_view_proj * vec4(ndc, 0.0, 1.0);
    vec4 far = frame.inverse_view_proj * vec4(ndc, 1.0, 1.0);
    vec3 e = near.xyz / near.w;
    vec3 d = far.xyz / far.w - e;

    // The grid (water_mesh in src/scene/water.rs): g x g vertices over the water's box
    // across, centred on the origin, the first at its (-x, -z) corner.
    vec3 lower, upper;
    water_box(pc.indices.x != 0u, lower, upper);
    uint cells = uint(sqrt(float(frame.counts.z / 2u)) + 0.5);
    uint g = cells + 1u;
    vec2 size = upper.xz - lower.xz;
    vec2 cell = size / float(cells);

    // The ray's span between the near plane (s = 0) and the far plane (s = 1) where it
    // lies over the water and between its lowest and highest heights.
    // A ray parallel to two sides of the box lies between them or meets nothing.
    vec3 towards = mix(d, vec3(1e-30), lessThan(abs(d), vec3(1e-30)));
    vec3 at_lower = (lower - e) / towards, at_upper = (upper - e) / towards;
    vec3 first = min(at_lower, at_upper), last = max(at_lower, at_upper);
    float enter = max(0.0, max(first.x, max(first.y, first.z)));
    float leave = min(1.0, min(last.x, min(last.y, last.z)));
    if (enter > leave) return false;

    // The cells the ray crosses, in order (a 2D digital differential analyser).
    vec2 start = (e.xz + enter * d.xz) / cell + 0.5 * float(cells);
    ivec2 c = clamp(ivec2(floor(start)), ivec2(0), ivec2(cells - 1u));
    ivec2 dir = ivec2(sign(d.xz));
    // Distances to the next cell boundary across x and along z, and between boundaries
    // (huge for a ray parallel to them, which then never crosses one).
    vec2 per_cell = abs(cell / towards.xz);
    vec2 ahead = vec2(c) + step(vec2(0.0), d.xz) - 0.5 * float(cells);
    vec2 next = (ahead * cell - e.xz) / towards.xz;
    float hit = 2.0;
    uvec3 corners = uvec3(0u);
    vec2 weights = vec2(0.0);
    // The cells from where the ray enters the box to where it leaves it, in order (as
    // many as the walk steps across and along); past the first cell that meets the
    // mesh, nothing is done. No break: with breaks in this loop lavapipe's memory grew
    // with every dispatch (README, "Performance").
    vec2 end = (e.xz + leave * d.xz) / cell + 0.5 * float(cells);
    ivec2 last_cell = clamp(ivec2(floor(end)), ivec2(0), ivec2(cells - 1u));
    uint steps = uint(abs(last_cell.x - c.x) + abs(last_cell.y - c.y)) + 1u;
    for (uint k = 0u; k < steps; ++k) {
        if (hit <= 1.0) continue;
        uint a = uint(c.y) * g + uint(c.x);
        // The cell's two triangles, as the mesh's indices list them; its corners where
        // the mesh puts them across (only their heights vary).
        uvec3 t0 = uvec3(a, a + g, a + g + 1u), t1 = uvec3(a, a + g + 1u, a + 1u);
        vec2 x = (vec2(c.x, c.x + 1) / float(cells) - 0.5) * size.x;
        vec2 z = (vec2(c.y, c.y + 1) / float(cells) - 0.5) * size.y;
        vec3 p0 = vec3(x[0], water_vertices[2u * a].y, z[0]);
        vec3 p1 = vec3(x[0], water_vertices[2u * (a + g)].y, z[1]);
        vec3 p2 = vec3(x[1], water_vertices[2u * (a + g + 1u)].y, z[1]);
        vec3 p3 = vec3(x[1], water_vertices[2u * (a + 1u)].y, z[0]);
        vec2 w;
        float s = triangle_hit(e, d, p0, p1, p2, w);
        if (s >= 0.0 && s < hit) {
            hit = s;
            corners = t0;
            weights = w;
        }
        s = triangle_hit(e, d, p0, p2, p3, w);
        if (s >= 0.0 && s < hit) {
            hit = s;
            corners = t1;
            weights = w;
        }
        bool across = next.x < next.y;
        c += across ? ivec2(dir.x, 0) : ivec2(0, dir.y);
        next += across ? vec2(per_cell.x, 0.0) : vec2(0.0, per_cell.y);
        c = clamp(c, ivec2(0), ivec2(cells - 1u));
    }
    if (hit > 1.0) return false;

    // Interpolated between the corners, as the rasteriser would: flat water's points lie
    // at its height exactly, where e + hit d is off by its rounding, above or below a
    // plate lying on the water.
    vec3 b = vec3(1.0 - weights.x - weights.y, weights);
    world = b.x * vertex_position(corners.x) + b.y * vertex_position(corners.y)
          + b.z * vertex_position(corners.z);
    world_normal = b.x * vertex_normal(corners.x) + b.y * vertex_normal(corners.y)
                 + b.z * vertex_normal(corners.z);
    vec4 clip = frame.view_proj * vec4(world, 1.0);
    depth = clip.z / clip.w;
    return true;
}

void main() {
    ivec2 pixel = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(vec2(pixel), frame.reflection.zw))) return;
    vec3 world, world_normal;
    float depth;
    if (meet_water(pixel, world, world_normal, depth)) {
        imageStore(water_surface[0], pixel, vec4(world, depth));
        imageStore(water_surface[1], pixel, vec4(world_normal, 0.0));
    } else {
        imageStore(water_surface[0], pixel, vec4(0.0));
    }
}
