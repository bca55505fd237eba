#version 450
// Light visibility: each texel of object pc.indices.x's textures, the share of its
// surface the refracted sunlight reaches. The surface point the depth texture holds is
// tested against the depth map along t_mean, which holds every object under the water:
// one refracted direction for all beams (the waves tilt each beam's own by a few
// degrees; README, "Light visibility").
#include "common.glsl"

layout(location = 0) out float visible;

void main() {
    uint o = pc.indices.x;
    ObjectFrame f = objects[o];
    ivec2 texel = ivec2(gl_FragCoord.xy);
    float d = texelFetch(depth_texture(o), texel, 0).r;
    visible = 1.0;
    if (d >= 1.0) return;
    vec2 uv = gl_FragCoord.xy / float(frame.counts.w);
    vec3 p = from_texture(f, vec3(uv, d));
    // The diffuse map's alpha is the surface's cosine to t_mean, the depth map's axis.
    float cos_n = texelFetch(diffuse_map(o), texel, 0).a;
    visible = light_reaches(under_water_depth_image, frame.under_water, p, cos_n);
}
