#version 450
// Caustic map, first step: which slabs of the object's depth texture hold surface in
// each tile. A beam's intersection triangle with plane k can only be accepted where
// slab k has surface, so beams.comp lists only beams that land on such tiles.
#define WRITES_SLAB_TILES
#define PLANES_METHOD
#include "common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

void main() {
    uint o = pc.indices.x;
    ivec2 size = textureSize(depth_textures[o], 0);
    ivec2 texel = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(texel, size))) return;
    uint k = slab_of(texelFetch(depth_textures[o], texel, 0).r, planes());
    if (k >= planes()) return;
    uvec2 tile = uvec2(texel) * SLAB_TILES / uvec2(size);
    atomicOr(slab_tiles[slab_tile_word(o, tile, k)], 1u << (k % 32u));
}
