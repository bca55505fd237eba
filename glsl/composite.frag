#version 450
// Composite, step 3 (paper eq. 4): I_o = I_c * I_d + I_a, with I_d = albedo * cos and
// I_a = albedo * ambient, in units of E0. With caustics off (`UNIFORM_LIGHT`), I_c is
// that of flat water lit evenly: E0 |L.y| T / |t_mean.y|, T the Fresnel transmittance at
// the sun's angle (no absorption), so that the picture keeps its brightness without the
// caustic pattern, and with shadows on only where the refracted sun reaches (the
// visibility map).
//
// The caustic map carries green's absorption along each beam; red and blue take theirs
// here, over the texel's path under flat water: from the surface point up along
// t_mean to the rest level. Beams reach a texel along paths that differ from it by the
// waves' height and tilt (a few cm), so red is off by about (K_r - K_g) times that
// (README, "Water colour").
#include "common.glsl"

layout(location = 0) out vec4 shaded;

void main() {
    uint o = pc.indices.x;
    ivec2 texel = ivec2(gl_FragCoord.xy);
    vec4 d = texelFetch(diffuse_maps[o], texel, 0);
    float ic = texelFetch(caustic_maps[o], texel, 0).r;
#ifdef FLOOR
    // The floor: the two maps read, the shaded map written.
    shaded = vec4(ic * d.rgb, 1.0);
    return;
#endif
    // Caustics off is a variant of its own (`UNIFORM_LIGHT`): lavapipe runs both sides
    // of a branch, and this side took about a sixth of the composite's time.
    vec3 colour = vec3(1.0);
#ifdef UNIFORM_LIGHT
    float cos_l = abs(frame.light.y);
    float transmit = frame.water.z > 0.5 ? 1.0 - fresnel_reflectance(cos_l, frame.water.x) : 1.0;
    ic = frame.light.w * cos_l * transmit / max(abs(frame.t_mean.y), 1e-6);
    if (shadows_on()) ic *= visibility_at(o, texel);
#else
    float size = float(frame.counts.w);
    float z = texelFetch(depth_textures[o], texel, 0).r;
    vec3 p = from_texture(objects[o], vec3((vec2(texel) + 0.5) / size, min(z, 1.0)));
    float path = max(-p.y, 0.0) / max(abs(frame.t_mean.y), 1e-3);
    colour = exp(-(frame.absorption.rgb - frame.water.y) * path);
#endif
    vec3 i_d = d.rgb * d.a;
    vec3 i_a = d.rgb * frame.t_mean.w * frame.light.w;
    shaded = vec4(ic * colour * i_d + i_a, 1.0);
}
