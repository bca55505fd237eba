#version 450
// tests/shared_math.rs: evaluates the shared functions of common.glsl on one input
// record per invocation, for comparison with their twins in src/optics.rs. Case i
// uses object frame case_frames[i] (the frame's `objects` hold only MAX_OBJECTS) and
// water triangle i; pc.indices: (first case, count).
#include "common.glsl"

layout(local_size_x = 64) in;

struct Case {
    vec4 incident;  // xyz: refract's i, w: its eta
    vec4 normal;    // xyz: refract's n, w: Fresnel's cos_i
    vec4 scalars;   // x: Fresnel's eta, y: slab_of's z, z: meet_plane's depth, w: sunlit
    uvec4 ints;     // x: slab_of's n, y: plane_depth's k, z: its n, w: corner | on_surface << 2
    vec4 point;     // xyz: to_texture's point
    vec4 q[3];      // caustic_corner's and area_across's q (xyz) and s (w)
    vec4 t[3];      // the beam's rays, as the CPU computes them
    vec4 receiver;  // xyz: surface normal n
    vec4 colour;    // rgb: tone_map's input
};

struct Result {
    vec4 refracted;   // xyz
    vec4 scalars;     // x: Fresnel, y: plane_depth, z: texel_area, w: area_across
    uvec4 ints;       // x: slab_of, y: meet_plane ok, z: caustic_corner ok
    vec4 texture;     // xyz: to_texture, w: crest_sunlit
    vec4 met[3];      // meet_plane's q (xyz) and s (w)
    vec4 loaded_p[3]; // water_beam's p
    vec4 loaded_t[3]; // water_beam's t
    vec4 corner;      // caustic_corner: tex (xy), intensity, plane_irradiance
    vec4 tone;        // rgb: tone_map
    vec4 sky;         // rgb: sky_radiance along the incident direction
};

layout(set = 1, binding = 0, std430) readonly buffer Cases { Case cases[]; };
layout(set = 1, binding = 1, std430) writeonly buffer Results { Result results[]; };
layout(set = 1, binding = 2, std430) readonly buffer CaseFrames { ObjectFrame case_frames[]; };

void main() {
    if (gl_GlobalInvocationID.x >= pc.indices.y) return;
    uint i = pc.indices.x + gl_GlobalInvocationID.x;
    Case c = cases[i];
    ObjectFrame f = case_frames[i];
    Result r;

    r.refracted = vec4(refract(c.incident.xyz, c.normal.xyz, c.incident.w), 0.0);
    r.scalars.x = fresnel_reflectance(c.normal.w, c.scalars.x);
    r.scalars.y = plane_depth(c.ints.y, c.ints.z);
    r.scalars.z = texel_area(f);
    vec3 q[3];
    float s[3];
    vec3 t[3];
    for (int j = 0; j < 3; ++j) {
        q[j] = c.q[j].xyz;
        s[j] = c.q[j].w;
        t[j] = c.t[j].xyz;
    }
    r.scalars.w = area_across(q, f.v.xyz);
    r.ints = uvec4(slab_of(c.scalars.y, c.ints.x), 0u, 0u, 0u);
    r.texture = vec4(to_texture(f, c.point.xyz), crest_sunlit(i));

    vec3 p[3];
    vec3 lt[3];
    water_beam(i, p, lt);
    for (int j = 0; j < 3; ++j) {
        r.loaded_p[j] = vec4(p[j], 0.0);
        r.loaded_t[j] = vec4(lt[j], 0.0);
    }
    // The CPU's rays, so that each function is compared on the same inputs.
    vec3 mq[3];
    float ms[3];
    r.ints.y = uint(meet_plane(p, t, f.v.xyz, c.scalars.z, mq, ms));
    for (int j = 0; j < 3; ++j) r.met[j] = vec4(mq[j], ms[j]);

    vec2 tex;
    float intensity;
    float irradiance;
    uint corner = c.ints.w & 3u;
    bool on_surface = (c.ints.w & 4u) != 0u;
    float flux = beam_flux_of(p, c.scalars.w);
    r.ints.z = uint(caustic_corner(f, t, flux, q, s, corner, on_surface, c.receiver.xyz,
                                   tex, intensity, irradiance));
    r.corner = vec4(tex, intensity, irradiance);
    r.tone = vec4(tone_map(c.colour.rgb), 0.0);
    r.sky = vec4(sky_radiance(normalize(c.incident.xyz)), 0.0);
    results[i] = r;
}
