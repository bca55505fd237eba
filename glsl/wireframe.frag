#version 450
// Wireframe of the water surface, drawn over the frame with polygon mode LINE: a pale
// line colour, darker where the surface tilts, brighter on the crests.
layout(location = 0) in vec3 world;
layout(location = 1) in vec3 world_normal;
layout(location = 0) out vec4 colour;

void main() {
    float up = abs(normalize(world_normal).y);
    float crest = clamp(1.0 + 2.0 * world.y, 0.5, 1.5);
    colour = vec4(vec3(0.55, 0.85, 1.0) * (0.6 + 0.4 * up) * crest, 1.0);
}
