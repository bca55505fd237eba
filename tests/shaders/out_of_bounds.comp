#version 450
// GPU-assisted validation's check (tests/gpu_assisted.rs): invocation i writes
// values[i] for i < pc.count, whatever the buffer's length.
layout(local_size_x = 64) in;
layout(set = 0, binding = 0, std430) buffer Values { uint values[]; };
layout(push_constant) uniform Push { uint count; } pc;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i < pc.count) values[i] = i + 1u;
}
