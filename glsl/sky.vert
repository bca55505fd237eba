#version 450
// One triangle covering the target at the far plane (depth 1).
void main() {
    vec2 uv = vec2((gl_VertexIndex << 1) & 2, gl_VertexIndex & 2);
    gl_Position = vec4(2.0 * uv - 1.0, 1.0, 1.0);
}
