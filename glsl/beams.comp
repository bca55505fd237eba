#version 450
// Caustic map, second step: for one water triangle and every object, every reference
// plane where its beam lands on a tile holding that plane's slab. The triangle goes on
// that object's list for the plane, and the list's indirect draw grows by one triangle (or
// two, where the plane meets the beam partly above the water in a quadrilateral): the
// beams met wholly below the water on one side of the list, the others on its clipped
// side (clipped_list_entry).
// One invocation walks every object's planes of one batch (pc.indices.z the first, .w
// how many the lists hold), so the beam is loaded and refracted once per batch, not once
// per object and plane. The dispatch may be two-dimensional (more groups than
// maxComputeWorkGroupCount[0]).
#define WRITES_BEAM_LISTS
#define PLANES_METHOD
#include "common.glsl"

layout(local_size_x = 64) in;

// Where each corner ray meets object f's depths z' = 0 and 1: its texture points there,
// q0[i] and q1[i], which both narrowings below read. False where a ray runs along the
// planes (nothing is narrowed then).
bool rays_through_box(ObjectFrame f, vec3 p[3], vec3 t[3], out vec3 q0[3], out vec3 q1[3]) {
    for (int i = 0; i < 3; ++i) {
        float tv = dot(t[i], f.v.xyz);
        if (abs(tv) < 1e-6) return false;
        float s0 = (f.v.w - dot(p[i], f.v.xyz)) / tv;
        float s1 = s0 + f.extent.z / tv;
        q0[i] = to_texture(f, p[i] + s0 * t[i]);
        q1[i] = to_texture(f, p[i] + s1 * t[i]);
    }
    return true;
}

// For a flat object (every surface under the water in the plane f.plane), narrows the
// planes [first, last) to those whose slab the beam can share with that surface. Along
// corner ray i, g_i(z) = (the surface's depth under the ray's point at depth z) - z is
// linear and crosses 0 where the ray meets the surface; plane k at depth z_k can accept
// a texel only if the beam's g over its footprint there comes within half a slab of 0.
// Where every g_i falls the same way (w_i of one sign), that holds only within half a
// slab (in g) of some ray's crossing, widened below. Left as it is for a surface or a
// ray along the planes, or rays that approach the surface from both sides.
void narrow_to_surface(ObjectFrame f, vec3 q0[3], vec3 q1[3], uint n, inout uint first, inout uint last) {
    vec3 nrm = f.plane.xyz;
    float nv = dot(nrm, f.v.xyz);
    if (dot(nrm, nrm) < 0.5 || abs(nv) < 1e-3) return;
    // The surface's depth over texture point (x', y'): c0 + cx x' + cy y'.
    float na = dot(nrm, f.a.xyz), nb = dot(nrm, f.b.xyz);
    float cx = -na * f.extent.x / (nv * f.extent.z);
    float cy = -nb * f.extent.y / (nv * f.extent.z);
    float c0 = -(f.plane.w + na * f.a.w + nb * f.b.w + nv * f.v.w) / (nv * f.extent.z);
    // Half a slab, widened by a texel's slope (the one-texel splat), by how far the
    // surface may lie off its plane (Object::plane holds its points to 1e-5 of their
    // extent, or 1e-5 m) and by rounding: a floor seen straight down lies in a box a
    // few millimetres deep, on a slab boundary.
    float off_plane = 1e-5 * max(max(f.extent.x, f.extent.y), max(f.extent.z, 1.0))
                    + 1e-6 * (abs(f.v.w) + f.extent.z);
    float h = 0.5 / float(n) + 1e-4 + (abs(cx) + abs(cy)) / float(frame.counts.w)
            + off_plane / f.extent.z;
    float zlo = 1e30, zhi = -1e30;
    float falls = 0.0;
    for (int i = 0; i < 3; ++i) {
        float g0 = c0 + cx * q0[i].x + cy * q0[i].y;
        float w = c0 + cx * q1[i].x + cy * q1[i].y - 1.0 - g0;
        if (abs(w) < 1e-6) return;
        if (falls != 0.0 && sign(w) != falls) return;
        falls = sign(w);
        float crossing = -g0 / w;
        float reach = h / abs(w);
        zlo = min(zlo, crossing - reach);
        zhi = max(zhi, crossing + reach);
    }
    // Plane k lies at z_k = (k + 1/2) / n.
    float k_lo = clamp(ceil(zlo * float(n) - 0.5), 0.0, float(n));
    float k_hi = clamp(floor(zhi * float(n) - 0.5) + 1.0, 0.0, float(n));
    first = max(first, uint(k_lo));
    last = min(last, uint(k_hi));
}

// Narrows the planes [first, last) to those where the beam's intersection triangle may
// touch the object's textures: lands_on_slab refuses a triangle whose texel coordinates all
// lie more than a texel beyond one side of the texture. Along each corner ray they are
// linear in the depth, so for each side the depths where all three lie beyond it are
// one interval; the planes from the first to the last outside all four are kept (a gap
// between two intervals is walked). With a margin of two texels, so that rounding
// cannot take away a plane that lands_on_slab would accept.
void narrow_to_texture(vec3 q0[3], vec3 q1[3], uint n, inout uint first, inout uint last) {
    if (first >= last) return;
    float margin = 2.0 / float(frame.counts.w);
    // Corner i's texel coordinates at depth z: a[i] + b[i] z.
    vec2 a[3], b[3];
    for (int i = 0; i < 3; ++i) {
        a[i] = q0[i].xy;
        b[i] = q1[i].xy - q0[i].xy;
    }
    // Side j: coordinate j / 2 below -margin (j even) or above 1 + margin (j odd).
    vec2 beyond[4];
    for (int j = 0; j < 4; ++j) {
        int c = j / 2;
        float sgn = (j & 1) != 0 ? 1.0 : -1.0;
        float edge = (j & 1) != 0 ? 1.0 + margin : -margin;
        vec2 z = vec2(-1e30, 1e30);
        for (int i = 0; i < 3; ++i) {
            // Beyond where d + w z > 0.
            float d = sgn * (a[i][c] - edge), w = sgn * b[i][c];
            if (w > 0.0) z.x = max(z.x, -d / w);
            else if (w < 0.0) z.y = min(z.y, -d / w);
            else if (!(d > 0.0)) z = vec2(1e30, -1e30);
        }
        beyond[j] = z;
    }
    // Plane k lies at z_k = (k + 1/2) / n.
    float lo = (float(first) + 0.5) / float(n), hi = (float(last) - 0.5) / float(n);
    for (int pass = 0; pass < 4; ++pass) {
        for (int j = 0; j < 4; ++j) {
            if (lo > beyond[j].x && lo < beyond[j].y) lo = beyond[j].y;
            if (hi > beyond[j].x && hi < beyond[j].y) hi = beyond[j].x;
        }
    }
    if (!(lo <= hi)) {
        last = first;
        return;
    }
    // Back to planes, with a thousandth of a plane to spare: an end not moved is a
    // plane's own depth, which rounding may put just past it.
    first = max(first, uint(clamp(ceil(lo * float(n) - 0.5 - 1e-3), 0.0, float(n))));
    last = min(last, uint(clamp(floor(hi * float(n) - 0.5 + 1e-3) + 1.0, 0.0, float(n))));
}

void main() {
    uint tri = gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x
        + gl_GlobalInvocationID.x;
    uint n = planes();
    uint first = pc.indices.z;
    uint capacity = pc.indices.w;
    uint last = min(n, first + capacity);
    if (tri == 0u) {
        // Each list is drawn once; its vertex count was cleared to 0 before this pass.
        for (uint o = 0u; o < frame.counts.y; ++o) {
            for (uint k = first; k < last; ++k) {
                beam_draws[beam_draw(o, k, false)].y = 1u;
                beam_draws[beam_draw(o, k, true)].y = 1u;
            }
        }
    }
    // A beam without flux (in a shadow, facing away from the sun) draws nothing.
    if (tri >= frame.counts.z || !(beam_flux(tri) > 0.0)) return;
    vec3 p[3];
    vec3 t[3];
    load_beam(tri, p, t);
    for (uint o = 0u; o < frame.counts.y; ++o) {
        ObjectFrame f = objects[o];
        uint from = first, to = last;
        vec3 q0[3], q1[3];
        if (!full_walk() && rays_through_box(f, p, t, q0, q1)) {
            narrow_to_surface(f, q0, q1, n, from, to);
            narrow_to_texture(q0, q1, n, from, to);
        }
        for (uint k = from; k < to; ++k) {
            vec3 q[3];
            float s[3];
            float depth = f.v.w + plane_depth(k, n) * f.extent.z;
            if (!meet_plane(p, t, f.v.xyz, depth, q, s)) continue;
            uint entries = clipped_triangles(s);
            if (entries == 0u) continue;
            vec2 t0 = to_texture(f, q[0]).xy, t1 = to_texture(f, q[1]).xy, t2 = to_texture(f, q[2]).xy;
            if (!lands_on_slab(o, k, t0, t1, t2)) continue;
            bool whole = wholly_below(s);
            uint slot = atomicAdd(beam_draws[beam_draw(o, k, !whole)].x, 3u * entries) / 3u;
            if (whole) {
                beam_lists[beam_list_start(o, k, first, capacity) + slot] = tri;
            } else {
                beam_lists[clipped_list_entry(o, k, first, capacity, slot)] = tri;
                if (entries == 2u) beam_lists[clipped_list_entry(o, k, first, capacity, slot + 1u)] = tri | CLIPPED_HALF;
            }
        }
    }
}
