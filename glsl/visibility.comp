#version 450
// Light visibility: each texel of object pc.indices.x's textures, the share of its
// surface the refracted sunlight reaches. The surface point the depth texture holds is
// tested against the depth map along t_mean, which holds every object under the water:
// one refracted direction for all beams (the waves tilt each beam's own by a few
// degrees; README, "Light visibility").
#define WRITES_VISIBILITY
#include "common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

void main() {
    uint o = pc.indices.x;
    uint size = frame.counts.w;
    uvec2 texel = gl_GlobalInvocationID.xy;
    if (any(greaterThanEqual(texel, uvec2(size)))) return;
    float d = texelFetch(depth_textures[o], ivec2(texel), 0).r;
    float visible = 1.0;
    if (d < 1.0) {
        vec3 p = from_texture(objects[o], vec3((vec2(texel) + 0.5) / float(size), d));
        // The diffuse map's alpha is the surface's cosine to t_mean, the map's axis.
        float cos_n = texelFetch(diffuse_maps[o], ivec2(texel), 0).a;
        visible = light_reaches(UNDER_WATER, p, cos_n);
    }
    visibility[(o * size + texel.y) * size + texel.x] = visible;
}
