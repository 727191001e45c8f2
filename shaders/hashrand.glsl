// Numbers from pcg3d hashes for the glint (peer) methods; the float64 twins are unit24 and
// gaussian in usdsparkle/core/pcg.py, so both backends draw the same values.
#include "common.glsl"

// The top 24 bits of a hash as a float in [0, 1) (exact in float32).
float hashUnit24(uint h) { return float(h >> 8u) / 16777216.0; }

// A standard normal number from two hashes (Box-Muller; h1's uniform is in (0, 1)).
float hashGaussian(uint h1, uint h2) {
    float u1 = (float(h1 >> 8u) + 0.5) / 16777216.0;
    return sqrt(-2.0 * log(u1)) * cos(2.0 * PI * hashUnit24(h2));
}
