#version 450
// Caustic map, first step: every water triangle's beam (`Beam`), its corners, refracted
// edge rays and flux, once per frame, for the later steps that list and draw the beams
// (each would otherwise work them out again for every object, plane and corner). The
// dispatch may be two-dimensional (more groups than maxComputeWorkGroupCount[0]).
#define WRITES_BEAMS
#include "common.glsl"

layout(local_size_x = 64) in;

void main() {
    uint tri = gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x
        + gl_GlobalInvocationID.x;
    if (tri >= frame.counts.z) return;
    vec3 p[3];
    vec3 t[3];
    water_beam(tri, p, t);
    Beam b;
    for (int i = 0; i < 3; ++i) {
        b.p[i] = vec4(p[i], 0.0);
        b.t[i] = vec4(t[i], 0.0);
    }
    b.p[0].w = beam_flux_of(p, beam_sunlit(tri));
    beams[tri] = b;
}
