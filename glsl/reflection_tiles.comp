#version 450
// Reflection: the nearest distance in each tile of the mirror view, one invocation a
// tile, so that water.frag marches only the reflected rays that come near a surface.
#define WRITES_REFLECTION_TILES
#include "common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

void main() {
    uvec2 tiles = reflection_tile_count();
    uvec2 tile = gl_GlobalInvocationID.xy;
    if (any(greaterThanEqual(tile, tiles))) return;
    uvec2 size = uvec2(frame.reflection.zw);
    uvec2 lo = tile * REFLECTION_TILE;
    uvec2 hi = min(lo + REFLECTION_TILE, size);
    float nearest = 65504.0;
    for (uint y = lo.y; y < hi.y; ++y) {
        for (uint x = lo.x; x < hi.x; ++x) {
            nearest = min(nearest, unpackHalf2x16(reflection_view[y * size.x + x].y).y);
        }
    }
    reflection_tiles[tile.y * tiles.x + tile.x] = nearest;
}
