#version 450
// Image-space caustic mapping (Shah et al., Wallace), first step: for every water vertex,
// where its refracted light ray p + s t (t = refract(L, n, 1/eta)) first meets object o's
// surface, found by marching the ray through the object's depth texture.
//
// The march shares the planes method's knob: it samples the ray at the reference planes'
// depths z'_k = (k + 1/2) / N inside the object's box (with fitted planes, at the depths
// the object's fitted planes lie at), then at the point where the ray leaves the box.
// The first sample whose z' lies at or behind the depth texture's value
// D(x', y') (where D < 1: surface present) is bracketed with the previous sample (the
// box entry for the first one), a fixed 6-step bisection refines it, and a last secant
// step puts the hit where the ray's depth meets the depth texture's between the final
// bracket's ends (relief mapping's closing step: without it the hit lies anywhere in the
// bracket, which at few samples is as wide as a water triangle's beam). A ray that
// leaves the box without such a sample, or does not advance along v_r, meets nothing:
// s = -1; so does one that ends the refinement still far behind the surface (it passed
// behind a silhouette: light shadowed, with the visibility map, by what the texture
// shows in front). With the hit goes the surface's normal there, from the depth texture's
// differences: once per vertex, for all the triangles that share it.
// pc.indices: (object, water vertices, first object of the batch the hits hold, whether
// the planes are fitted: the march samples their depths, and a flat object's rays meet
// its plane instead).
#define WRITES_HITS
#define IMAGE_SPACE_METHOD
#define PLANE_FIT
#include "common.glsl"

layout(local_size_x = 256) in;

const int BISECTION_STEPS = 6;
// Sub-samples of an interval in which the ray leaves the surface's texels (see march).
const int EDGE_STEPS = 16;

// How far the ray's point at s lies behind the surface the depth texture holds (z' - D),
// or -2 where there is no surface. Samples lie inside the box's (x', y')
// range by construction; the clamp only absorbs rounding at its faces.
float gap(uint o, ObjectFrame f, vec3 origin, vec3 r, float s) {
    vec3 c = to_texture(f, origin + s * r);
    float d = textureLod(depth_textures[o], clamp(c.xy, vec2(0.0), vec2(1.0 - 1e-6)), 0.0).r;
    return d < 1.0 ? c.z - d : -2.0;
}

bool behind_surface(uint o, ObjectFrame f, vec3 origin, vec3 r, float s) {
    return gap(o, f, origin, r, s) >= 0.0;
}

// The march's samples: with fitted planes (pc.indices.w), object o's march depths, the
// depths its planes lie at (fit_planes.comp); else the reference planes' depths.
bool at_fitted_depths() { return pc.indices.w != 0u; }

uint depth_samples(uint o) { return at_fitted_depths() ? march_counts[o] : planes(); }

float depth_sample(uint o, uint k, uint n) {
    return at_fitted_depths() ? march_depths[o * MARCH_DEPTHS + k] : plane_depth(k, n);
}

// Distance along r to the first surface of object o, or -1.
float march(uint o, vec3 origin, vec3 r) {
    ObjectFrame f = objects[o];
    uint n = depth_samples(o);
    float dz = dot(r, f.v.xyz);
    if (dz < 1e-4) return -1.0;
    float z0 = dot(origin, f.v.xyz);
    // The interval of s >= 0 where the ray is inside the box: 0 <= x', y', z' <= 1.
    vec3 o3 = vec3(dot(origin, f.a.xyz) - f.a.w, dot(origin, f.b.xyz) - f.b.w, z0 - f.v.w);
    vec3 r3 = vec3(dot(r, f.a.xyz), dot(r, f.b.xyz), dz);
    float enter = 0.0;
    float leave = 1e30;
    for (int i = 0; i < 3; ++i) {
        if (abs(r3[i]) < 1e-9) {
            if (o3[i] < 0.0 || o3[i] >= f.extent[i]) return -1.0;
        } else {
            float a = -o3[i] / r3[i];
            float b = (f.extent[i] - o3[i]) / r3[i];
            enter = max(enter, min(a, b));
            leave = min(leave, max(a, b));
        }
    }
    if (!(enter < leave)) return -1.0;
    // Planes after the entry, then the exit.
    float z_enter = (o3.z + enter * dz) / f.extent.z;
    // Even depths start at the first past the entry; fitted ones skip those before it.
    uint first = at_fitted_depths() ? 0u : uint(clamp(ceil(z_enter * float(n) - 0.5), 0.0, float(n)));
    float before = enter;
    float gap_before = gap(o, f, origin, r, enter);
    // The first interval in which the ray passes from over the surface, in front of it,
    // to over no surface: it may have passed behind the surface just before its edge (a
    // floor's edge at a wall the texture does not hold) between the two samples.
    // Without a closer look, few samples left wedges of floor along such walls dark.
    // It is sub-sampled once, after the march, so that the cost is once per ray.
    float edge_lo = -1.0;
    float edge_hi = -1.0;
    float lo = -1.0;
    float hi = -1.0;
    for (uint k = first; k <= n; ++k) {
        float s = k < n ? (depth_sample(o, k, n) * f.extent.z - o3.z) / dz : leave;
        if (s < before) continue;
        s = min(s, leave);
        float g = gap(o, f, origin, r, s);
        if (g < -1.5 && gap_before > -1.5 && edge_lo < 0.0) {
            edge_lo = before;
            edge_hi = s;
        }
        if (g >= 0.0) {
            lo = before;
            hi = s;
            break;
        }
        before = s;
        gap_before = g;
        if (s >= leave) break;
    }
    // A hit inside the edge interval comes before any later one.
    if (edge_lo >= 0.0) {
        for (int j = 1; j < EDGE_STEPS; ++j) {
            float sj = mix(edge_lo, edge_hi, float(j) / float(EDGE_STEPS));
            if (behind_surface(o, f, origin, r, sj)) {
                lo = mix(edge_lo, edge_hi, float(j - 1) / float(EDGE_STEPS));
                hi = sj;
                break;
            }
        }
    }
    if (hi < 0.0) return -1.0;
    for (int i = 0; i < BISECTION_STEPS; ++i) {
        float mid = 0.5 * (lo + hi);
        if (behind_surface(o, f, origin, r, mid)) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    float g_lo = gap(o, f, origin, r, lo);
    float g_hi = gap(o, f, origin, r, hi);
    // Still far behind the surface at the end of the final bracket: the ray did not
    // cross the surface the texture holds but passed behind it, beside a silhouette or
    // behind a nearer part (the light lands on a surface the texture does not show, or
    // on another object). A surface crossed is within the bracket's own depth span plus
    // 24 texels' width of it (steep sides step by several texels' depth per texel; the
    // teapot's landed flux against the reference: +38% with no limit, -19% at 8
    // texels, -5% at 24, +12% at 64).
    float texel = max(f.extent.x, f.extent.y) / float(frame.counts.w);
    if (g_hi > ((hi - lo) * dz + 24.0 * texel) / f.extent.z) return -1.0;
    if (g_lo < 0.0 && g_lo > -1.5 && g_hi > g_lo) {
        return clamp(lo + (hi - lo) * (-g_lo / (g_hi - g_lo)), lo, hi);
    }
    return 0.5 * (lo + hi);
}

// dD/dx' along `step` (one texel) at uv from the depth texture's differences, one-sided
// where one neighbour lies across an edge (no surface, or a jump of more than four
// texels' width in depth), 0 where both do.
float depth_slope(uint o, ObjectFrame f, vec2 uv, vec2 step, float d, float extent) {
    float jump = 4.0 * extent / float(frame.counts.w) / f.extent.z;
    float plus = textureLod(depth_textures[o], uv + step, 0.0).r;
    float minus = textureLod(depth_textures[o], uv - step, 0.0).r;
    bool has_plus = plus < 1.0 && abs(plus - d) < jump;
    bool has_minus = minus < 1.0 && abs(minus - d) < jump;
    float texel = length(step);
    if (has_plus && has_minus) return (plus - minus) / (2.0 * texel);
    if (has_plus) return (plus - d) / texel;
    if (has_minus) return (d - minus) / texel;
    return 0.0;
}

// The normal of object o's surface seen at texel coordinates uv: a flat object's plane's,
// else from its depth texture (where a surface meets v_r so obliquely that its depth
// changes by more than four texels' width per texel, a wall seen along its length, the
// differences read as edges and the normal as v_r).
vec3 surface_normal(uint o, ObjectFrame f, vec2 uv) {
    if (dot(f.plane.xyz, f.plane.xyz) > 0.5) return f.plane.xyz;
    float size = float(frame.counts.w);
    float d = textureLod(depth_textures[o], uv, 0.0).r;
    if (d >= 1.0) return f.v.xyz;
    // The surface is (x', y', D(x', y')) in the frame: world tangents along x' and y'.
    vec3 dx = f.a.xyz * f.extent.x + f.v.xyz * f.extent.z * depth_slope(o, f, uv, vec2(1.0 / size, 0.0), d, f.extent.x);
    vec3 dy = f.b.xyz * f.extent.y + f.v.xyz * f.extent.z * depth_slope(o, f, uv, vec2(0.0, 1.0 / size), d, f.extent.y);
    return normalize(cross(dx, dy));
}

void main() {
    uint o = pc.indices.x;
    uint vertices = pc.indices.y;
    uint i = gl_GlobalInvocationID.x;
    if (i >= vertices) return;
    // The same edge ray as water_beam's.
    vec3 p = water_vertices[2u * i].xyz;
    vec3 t = refract(frame.light.xyz, water_vertices[2u * i + 1u].xyz, 1.0 / frame.water.x);
    // With fitted planes a flat object's one plane is its own (fit_planes.comp): the ray
    // meets it there exactly and is not marched. The hit may lie off the object's
    // texels: the draw's depth test keeps what lands on its surface, so that a triangle
    // across the floor's edge is drawn in part rather than dropped (the march runs on
    // over the texture's clamped edge for the same).
    ObjectFrame f = objects[o];
    bool at_plane = pc.indices.w != 0u && dot(f.plane.xyz, f.plane.xyz) > 0.5;
    float s = at_plane ? to_plane(f, p, t) : march(o, p, t);
    vec3 hit = p + max(s, 0.0) * t;
    vec3 n = s >= 0.0 ? surface_normal(o, objects[o], to_texture(objects[o], hit).xy) : vec3(0.0);
    hits[(o - pc.indices.z) * vertices + i] = Hit(vec4(hit, s), vec4(n, 0.0));
}
