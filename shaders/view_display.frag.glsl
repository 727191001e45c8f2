// Viewer: the rendered image on screen. Linear radiance times 2^exposure, encoded with the
// sRGB curve (what `render` writes to PNG); normal as 0.5 n + 0.5; depth over its maximum.
// Defines: AOV_NORMAL, AOV_DEPTH (beauty and sparkle otherwise).
in vec2 v_uv;
out vec4 f_color;
uniform sampler2D u_image;
uniform float u_exposureScale;
uniform float u_depthMax;
uniform float u_dividerX;  // compare split: window x of the divider line (< 0: none)

vec3 srgbEncode(vec3 c) {
    c = clamp(c, 0.0, 1.0);
    return mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
}

void main() {
    vec4 texel = texture(u_image, v_uv);
#if AOV_NORMAL
    f_color = vec4(texel.rgb * 0.5 + 0.5, 1.0);
#elif AOV_DEPTH
    f_color = vec4(vec3(texel.r / max(u_depthMax, 1e-30)), 1.0);
#else
    f_color = vec4(srgbEncode(texel.rgb * u_exposureScale), 1.0);
#endif
    if (u_dividerX >= 0.0 && abs(gl_FragCoord.x - u_dividerX) < 1.0) f_color = vec4(1.0);
}
