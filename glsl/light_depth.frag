#version 450
// Light visibility: what can stand in the light's way. Along the sun in air, only what
// reaches above the lowest water level shadows the water (or what stands above it);
// along t_mean under the water, only what lies below the highest water level (within
// WATER_CONTACT, as the object textures clip) shadows what lies under it.
#include "common.glsl"

layout(location = 0) in float height;

void main() {
    bool in_air = pc.indices.y == 0u;
    if (in_air ? height < frame.water.w - WATER_CONTACT : height > frame.deep.w + WATER_CONTACT) discard;
}
