#version 450
// Camera pass, refraction: at every pixel that sees water in front of what stands above
// it (once per pixel, from the surface images the first step wrote, at the water's depth
// against the depth buffer), the eye ray is refracted with the interpolated normal and
// marched through every object's reference planes front to back; the first plane whose
// slab holds the depth texture's value at the ray's (x', y') is the hit (paper 3.3).
// A flat object (the pool's floor and each of its walls) is met at its plane instead.
// The nearest hit over all objects, by the distance to its surface (not its plane),
// gives the colour, eq. 4 at its hit (`shaded_at`); at equal distances (within 0.1 mm)
// the object listed later wins: what lies on another object is listed after it.
// With reflection on, the Fresnel share of the eye ray is reflected: it sees the
// geometry above the water, marched through the mirror view, or else the sky.
#ifndef NO_SUBGROUPS
#extension GL_KHR_shader_subgroup_arithmetic : require
#endif
// The caustic map's light, unless this is the variant for caustics off: fixed here, so
// that eq. 4 runs one side only.
#ifndef CAUSTICS_OFF
#define CAUSTICS_ON
#endif
#include "common.glsl"

// The water surface per pixel (`water_surface.comp`): world position (w: its depth, 0
// where the eye sees no water) and normal.
layout(set = 0, binding = BINDING_WATER_SURFACE, rgba32f) uniform readonly image2D water_surface[2];
layout(location = 0) out vec4 colour;

// Object o's depth texture at uv, interpolated between the four nearest texel centres
// where all four hold surface (a plane's depth is then exact, where nearest sampling
// is off by up to half a texel's slope: more than a plate's millimetre over a floor),
// else the nearest texel's, picked from the same four.
float surface_depth(uint o, vec2 uv) {
    float size = float(frame.counts.w);
    vec2 f = uv * size - 0.5;
    vec2 w = fract(f);
    // x: (i, j+1), y: (i+1, j+1), z: (i+1, j), w: (i, j), of the four texels around uv:
    // gathered at their shared corner, so that the sampler's sub-texel rounding picks
    // the four that w weighs (as shaded_at does).
    vec4 g = textureGather(depth_textures[o], (floor(f) + 1.0) / size, 0);
    if (max(max(g.x, g.y), max(g.z, g.w)) >= 1.0) {
        vec2 row = w.y >= 0.5 ? g.xy : g.wz;
        return w.x >= 0.5 ? row.y : row.x;
    }
    return mix(mix(g.w, g.z, w.x), mix(g.x, g.y, w.x), w.y);
}

// From the accepted sample at distance s (texture position t) on to the surface itself,
// where the ray's depth meets the depth texture's: a parallax step, then a secant step
// through the two points (exact on a plane), kept within the two points' span on either
// side. The distance returned is the surface's along the ray, not the plane's, so that
// the object in front is decided by its surfaces: a plate lying on the floor is in front
// of the floor at any plane count. Where the parallax step leaves the surface's texels
// the accepted sample stands.
float on_surface(uint o, ObjectFrame f, vec3 origin, vec3 r, float dz, float s, vec3 t,
                 out vec2 uv) {
    uv = t.xy;
    // g: how far the ray's point lies behind the surface, in normalised depth.
    float g0 = t.z - surface_depth(o, t.xy);
    float s1 = max(0.0, s - g0 * f.extent.z / dz);
    vec3 t1 = to_texture(f, origin + s1 * r);
    if (any(lessThan(t1.xy, vec2(0.0))) || any(greaterThanEqual(t1.xy, vec2(1.0)))) return s;
    float d1 = surface_depth(o, t1.xy);
    if (d1 >= 1.0) return s;
    float g1 = t1.z - d1;
    float s2 = s1;
    if (abs(g1 - g0) > 1e-9) {
        float span = abs(s1 - s);
        s2 = clamp(s1 - g1 * (s1 - s) / (g1 - g0), min(s, s1) - span, max(s, s1) + span);
        s2 = max(s2, 0.0);
    }
    uv = clamp(to_texture(f, origin + s2 * r).xy, vec2(0.0), vec2(1.0));
    return s2;
}

// Distance along r to flat object f's plane where the ray meets it inside the box
// across a and b (its texture position in t), or -1.
float plane_in_box(ObjectFrame f, vec3 origin, vec3 r, out vec3 t) {
    t = vec3(0.0);
    float s = to_plane(f, origin, r);
    if (s < 0.0) return -1.0;
    t = to_texture(f, origin + s * r);
    if (any(lessThan(t.xy, vec2(0.0))) || any(greaterThanEqual(t.xy, vec2(1.0)))) return -1.0;
    return s;
}

// Distance along r to the surface of flat object o (a floor, a wall: every surface under
// the water in the plane f.plane), or -1; its texel in uv. The ray meets the plane
// exactly; the depth texture says whether the object is there, and that nothing of it
// nearer along v_r (what lies above the water) covers the point: its depth there must be
// the plane's, to within a texel's slope of it.
float on_plane(uint o, ObjectFrame f, vec3 origin, vec3 r, out vec2 uv) {
    uv = vec2(0.0);
    vec3 n = f.plane.xyz;
    vec3 t;
    float s = plane_in_box(f, origin, r, t);
    if (s < 0.0) return -1.0;
    float d = textureLod(depth_textures[o], t.xy, 0.0).r;
    float slope = (abs(dot(n, f.a.xyz)) * f.extent.x + abs(dot(n, f.b.xyz)) * f.extent.y)
                / max(abs(dot(n, f.v.xyz)) * f.extent.z, 1e-9);
    if (d >= 1.0 || abs(d - t.z) > slope / float(frame.counts.w) + 1e-4) return -1.0;
    uv = t.xy;
    return s;
}

// The interval [enter, leave] of distances s >= 0 along r where the ray from origin is
// inside object f's box across a and b (0 <= x', y' < 1); false where there is none.
bool across_box(ObjectFrame f, vec3 origin, vec3 r, out float enter, out float leave) {
    vec2 o2 = vec2(dot(origin, f.a.xyz), dot(origin, f.b.xyz)) - vec2(f.a.w, f.b.w);
    vec2 r2 = vec2(dot(r, f.a.xyz), dot(r, f.b.xyz));
    enter = 0.0;
    leave = 1e30;
    for (int i = 0; i < 2; ++i) {
        if (abs(r2[i]) < 1e-9) {
            if (o2[i] < 0.0 || o2[i] >= f.extent[i]) return false;
        } else {
            float a = -o2[i] / r2[i];
            float b = (f.extent[i] - o2[i]) / r2[i];
            enter = max(enter, min(a, b));
            leave = min(leave, max(a, b));
        }
    }
    return enter <= leave;
}

// Distance along r to the surface hit in object o, or -1; its texel in uv.
//
// Plane k accepts the ray where the depth texture's value lies in its slab (DESIGN), or
// where the ray crossed the surface since plane k-1: the surface was behind slab k-1
// there and is now in front of slab k, by less than one plane spacing (the paper's
// threshold). Without the second rule a ray running oblique to v_r steps over the
// surface at slab boundaries ("late miss", paper Fig. 1) in a fixed fraction of cases
// however many planes there are; with it, holes close as N grows.
//
// The ray starts at the water, inside some slab. Where that slab's plane lies behind
// the start, the slab is sampled at the start instead: without that a surface just under
// the water (a plate 0.5 mm down) was seen only in the slabs whose plane lay ahead of
// the water, in bands. A surface of that slab in front of the start would lie above the
// water there, where the eye sees it directly (the direct draw hides this fragment).
float march(uint o, vec3 origin, vec3 r, out vec2 uv) {
    ObjectFrame f = objects[o];
    uint n = planes();
    float spacing = 1.0 / float(n);
    float dz = dot(r, f.v.xyz);
    // Rays running along the planes, or back up towards the eye, meet none of them.
    if (dz < 1e-4) return -1.0;
    float z0 = dot(origin, f.v.xyz);
    // Only planes where the ray is inside the box across a and b can hold a hit.
    float enter, leave;
    if (!across_box(f, origin, r, enter, leave)) return -1.0;
    // Plane k sits at s_k = (z_min + (k + 1/2) / n z_ext - z0) / dz.
    float k_enter = ((z0 + enter * dz - f.v.w) / f.extent.z) * float(n) - 0.5;
    float k_leave = ((z0 + leave * dz - f.v.w) / f.extent.z) * float(n) - 0.5;
    uint first = uint(clamp(floor(k_enter), 0.0, float(n)));
    uint last = uint(clamp(ceil(k_leave), -1.0, float(n) - 1.0) + 1.0);
    bool was_behind = false;
    float hit = -1.0;
    vec3 at = vec3(0.0);
    float z_start = (z0 - f.v.w) / f.extent.z;
    for (uint k = first; k < last; ++k) {
        float s = (f.v.w + plane_depth(k, n) * f.extent.z - z0) / dz;
        bool at_start = s < 0.0;
        if (at_start) {
            if (float(k + 1u) * spacing <= z_start) continue;
            s = 0.0;
        }
        vec3 t = to_texture(f, origin + s * r);
        if (any(lessThan(t.xy, vec2(0.0))) || any(greaterThanEqual(t.xy, vec2(1.0)))) {
            was_behind = false;
            continue;
        }
        float d = textureLod(depth_textures[o], t.xy, 0.0).r;
        float slab_front = float(k) * spacing;
        bool in_slab = slab_of(d, n) == k;
        bool crossed = was_behind && d < slab_front && d >= slab_front - spacing;
        if (in_slab || crossed) {
            hit = s;
            at = t;
            break;
        }
        was_behind = d >= slab_front + spacing;
    }
    // Outside the loop, so that fragments run side by side take the surface step once
    // together, not once for each plane at which one of them stops.
    return hit < 0.0 ? -1.0 : on_surface(o, f, origin, r, dz, hit, at, uv);
}

// The reflected ray from water point p along d, as the mirror view sees it: the clip
// position of its mirror image at s is origin + s along (linear in s), and its mirror
// image's distance from the eye |m + s dm|.
struct MirrorRay {
    vec4 origin;
    vec4 along;
    vec3 m;
    vec3 dm;
};

MirrorRay mirror_ray(vec3 p, vec3 d) {
    MirrorRay r;
    r.origin = frame.mirror_view_proj * vec4(p, 1.0);
    r.along = frame.mirror_view_proj * vec4(d, 0.0);
    r.m = vec3(p.x, -p.y, p.z) - frame.eye.xyz;
    r.dm = vec3(d.x, -d.y, d.z);
    return r;
}

// How far the ray's mirror image at s lies behind the surface the mirror view shows on
// its pixel (< 0: in front of it), and that pixel; false where the image is outside the
// view.
bool behind_mirror(MirrorRay r, float s, out float behind, out uint index) {
    vec4 clip = r.origin + s * r.along;
    behind = 0.0;
    index = 0u;
    if (clip.w <= 0.0) return false;
    vec2 ndc = clip.xy / clip.w;
    if (any(greaterThanEqual(abs(ndc), vec2(1.0)))) return false;
    uvec2 size = uvec2(frame.reflection.zw);
    uvec2 px = min(uvec2((0.5 * ndc + 0.5) * vec2(size)), size - 1u);
    index = px.y * size.x + px.x;
    float distance = unpackHalf2x16(reflection_view[index].y).y;
    behind = length(r.m + s * r.dm) - distance;
    return true;
}

// Radiance along the reflected ray from water point p, direction d: the first surface
// above the water it meets, else the sky. The ray's mirror image in y = 0, seen from
// the eye, runs across the mirror view's pixels (along one pixel only where the water
// is flat); it is stepped from the water up to the highest object, REFLECTION_STEP_PIXELS
// pixels a step (at most REFLECTION_STEPS), and the first step that passes behind the
// mirror view's surface by less than a step's length is the hit, found more closely by
// halving. A step that passes further behind went behind an occluder; geometry hidden
// there, or outside the view, is not seen (the sky is). A ray whose mirror image stays
// nearer than every surface in the view's tiles it crosses (most of them, away from the
// walls) is not stepped at all.
vec3 reflected(vec3 p, vec3 d) {
    float top = frame.reflection.y;
    if (d.y > 1e-4 && top > p.y) {
        MirrorRay r = mirror_ray(p, d);
        float reach = min((top - p.y) / d.y, 100.0);
        vec4 end = r.origin + reach * r.along;
        float pixels = 1e9;
        if (end.w > 0.0 && r.origin.w > 0.0) {
            vec2 a = (0.5 * r.origin.xy / r.origin.w + 0.5) * frame.reflection.zw;
            vec2 b = (0.5 * end.xy / end.w + 0.5) * frame.reflection.zw;
            pixels = length(b - a);
            // The ray's mirror image is at most as far as its ends; where every tile
            // its pixels cross holds nothing as near, it meets nothing.
            uvec2 tiles = reflection_tile_count();
            ivec2 lo = clamp(ivec2(floor(min(a, b) / float(REFLECTION_TILE))), ivec2(0), ivec2(tiles) - 1);
            ivec2 hi = clamp(ivec2(floor(max(a, b) / float(REFLECTION_TILE))), ivec2(0), ivec2(tiles) - 1);
            if (all(lessThanEqual(hi - lo, ivec2(3)))) {
                float nearest = 65504.0;
                for (int y = lo.y; y <= hi.y; ++y) {
                    for (int x = lo.x; x <= hi.x; ++x) {
                        nearest = min(nearest, reflection_tiles[uint(y) * tiles.x + uint(x)]);
                    }
                }
                float farthest = max(length(r.m), length(r.m + reach * r.dm));
                if (farthest < nearest) return sky_radiance(d);
            }
        }
        uint steps = uint(clamp(ceil(pixels / REFLECTION_STEP_PIXELS), 2.0, float(REFLECTION_STEPS)));
        float step = reach / float(steps);
        float before = 0.0;
        float hit = -1.0;
        uint index = 0u;
        for (uint k = 1u; k <= steps; ++k) {
            float s = step * float(k);
            float behind;
            if (!behind_mirror(r, s, behind, index)) break;
            if (behind >= 0.0 && behind <= step + 0.01) {
                hit = s;
                break;
            }
            before = s;
        }
        // Outside the loop, so that fragments run side by side halve once together,
        // not once for each step at which one of them stops.
        if (hit >= 0.0) {
            float lo = before, hi = hit;
            for (int i = 0; i < 5; ++i) {
                float mid = 0.5 * (lo + hi);
                float b;
                uint at;
                if (behind_mirror(r, mid, b, at) && b >= 0.0) {
                    hi = mid;
                    index = at;
                } else {
                    lo = mid;
                }
            }
            uvec2 texel = reflection_view[index];
            return vec3(unpackHalf2x16(texel.x), unpackHalf2x16(texel.y).x);
        }
    }
    return sky_radiance(d);
}

// Whether the ray from origin along r can meet flat object f at all, from its frame
// alone: its plane inside the box. False only where on_plane finds nothing.
bool may_meet_plane(ObjectFrame f, vec3 origin, vec3 r) {
    vec3 t;
    return plane_in_box(f, origin, r, t) >= 0.0;
}

// Whether the ray from origin along r can meet object f at all, from its frame alone:
// its box. False only where march finds nothing.
bool may_meet_box(ObjectFrame f, vec3 origin, vec3 r) {
    if (dot(r, f.v.xyz) < 1e-4) return false;
    float enter, leave;
    return across_box(f, origin, r, enter, leave);
}

// Whether object o's hit at distance s (< 0: none) is in front of the nearest so far,
// object nearest's at closest. Within 0.1 mm the object listed later wins: what lies on
// another object is listed after it.
bool nearer(float s, uint o, float closest, uint nearest) {
    return s >= 0.0 && s < closest + 1e-4 && (o > nearest || s < closest - 1e-4);
}

void main() {
    ivec2 pixel = ivec2(gl_FragCoord.xy);
    vec4 at = imageLoad(water_surface[0], pixel);
    // Not water: what the first step drew there stands, as it does where the depth test
    // finds it in front of the water.
    if (at.w == 0.0) discard;
    gl_FragDepth = at.w;
    vec3 world = at.xyz;
    vec3 world_normal = imageLoad(water_surface[1], pixel).xyz;
#ifdef FLOOR
    // The floor: the same fragments, a diffuse and a caustic map's texel read, the frame
    // written.
    ivec2 texel = ivec2(fract(world.xz) * float(frame.counts.w));
    vec4 d = texelFetch(diffuse_maps[0], texel, 0);
    float ic = texelFetch(caustic_maps[0], texel, 0).r;
    colour = vec4(tone_map(ic * d.rgb), 1.0);
    return;
#endif
    vec3 n = normalize(world_normal);
    vec3 i = normalize(world - frame.eye.xyz);
    float eta = frame.water.x;
    // Refraction off: the eye ray goes straight through the surface.
    vec3 r = refraction_on() ? refract(i, n, 1.0 / eta) : i;
    // Flat objects and the others in loops of their own, over the objects some ray of
    // the subgroup may meet: a shader compiled for a CPU (lavapipe) runs both sides of
    // every branch and ends only loops early, so a branch on the kind of object would
    // cost every object both the plane's test and the march, and a branch on whether
    // the ray meets it would cost every object its march whatever the ray meets.
    // The same loops for the test of whether a ray may meet each object at all.
    uint flat_objects = 0u;
    for (uint o = 0u; o < frame.counts.y; ++o) {
        if (dot(objects[o].plane.xyz, objects[o].plane.xyz) > 0.5) flat_objects |= 1u << o;
    }
    uint other_objects = ((1u << frame.counts.y) - 1u) & ~flat_objects;
    uint met = 0u;
    for (uint m = flat_objects; m != 0u; m &= m - 1u) {
        uint o = findLSB(m);
        if (may_meet_plane(objects[o], world, r)) met |= 1u << o;
    }
    for (uint m = other_objects; m != 0u; m &= m - 1u) {
        uint o = findLSB(m);
        if (may_meet_box(objects[o], world, r)) met |= 1u << o;
    }
#ifdef NO_SUBGROUPS
    met = ~0u;
#else
    // The objects any ray of the subgroup may meet; only they are visited.
    met = subgroupOr(met);
#endif
    other_objects &= met;
    flat_objects &= met;
    float closest = 1e30;
    uint nearest = 0u;
    vec2 nearest_uv = vec2(0.0);
    for (uint m = flat_objects; m != 0u; m &= m - 1u) {
        uint o = findLSB(m);
        vec2 uv;
        float s = on_plane(o, objects[o], world, r, uv);
        if (nearer(s, o, closest, nearest)) {
            closest = s;
            nearest = o;
            nearest_uv = uv;
        }
    }
    for (uint m = other_objects; m != 0u; m &= m - 1u) {
        uint o = findLSB(m);
        vec2 uv;
        float s = march(o, world, r, uv);
        if (nearer(s, o, closest, nearest)) {
            closest = s;
            nearest = o;
            nearest_uv = uv;
        }
    }
    // The object in front shaded (eq. 4) at its hit, once: visited over the objects in
    // front at some pixel of the subgroup, so that the maps are indexed alike across it.
    bool hit = closest < 1e30;
#ifdef NO_SUBGROUPS
    uint in_front = (1u << frame.counts.y) - 1u;
#else
    uint in_front = subgroupOr(hit ? 1u << nearest : 0u);
#endif
    vec3 seen = frame.deep.rgb;
    float path = path_under_water(world.y + closest * r.y);
    for (uint m = in_front; m != 0u; m &= m - 1u) {
        uint o = findLSB(m);
        if (hit && o == nearest) seen = shaded_at(o, nearest_uv, path);
    }
    // Absorbed along the eye's path under the water, per colour.
    if (hit) seen *= exp(-frame.absorption.rgb * closest);
    if (reflection_on()) {
        // reflect() does not depend on which way n faces.
        float reflectance = fresnel_reflectance(abs(dot(n, i)), eta);
        seen = mix(seen, reflected(world, reflect(i, n)), reflectance);
    } else if (frame.water.z > 0.5) {
        float reflectance = fresnel_reflectance(abs(dot(n, i)), eta);
        seen = mix(seen, frame.sky.rgb * frame.light.w, reflectance);
    }
    colour = vec4(tone_map(seen), 1.0);
}
