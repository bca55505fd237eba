#version 450
// Camera pass, first step: the water surface the eye sees, per pixel, for the refraction
// (`water.frag`) to read: its world position, with w = 1 where water is seen (the images
// are cleared to 0), and its normal, as the rasteriser interpolates them.
layout(location = 0) in vec3 world;
layout(location = 1) in vec3 world_normal;
layout(location = 1) out vec4 position;
layout(location = 2) out vec4 normal;

void main() {
    position = vec4(world, 1.0);
    normal = vec4(world_normal, 0.0);
}
