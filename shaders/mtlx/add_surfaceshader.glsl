// usdsparkle_add (surfaceshader): the sum of two surface shaders' radiance, the transparency of
// the base. Layers an additive surface (the sparkle's `surface`) over any surface shader,
// e.g. a standard_surface, which MaterialX's `layer` cannot take (it layers BSDFs).
void usdsparkle_add_surfaceshader(surfaceshader top, surfaceshader base, out surfaceshader result)
{
    result.color = top.color + base.color;
    result.transparency = base.transparency;
}
