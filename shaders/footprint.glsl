// The output pixel's footprint on the tangent plane by ray differentials (Igehy 1999), in object
// space, and metric triplanar surface coordinates. The float64 twin is
// usdsparkle/core/pixel_footprint.py, whose docstring gives the derivation.
//   perspective:  dP = e - rel (e.N) / (rel.N),  e = depth * (object-space pixel step)
//   orthographic: dP = e - F (e.N) / (F.N),      e = ray-origin step per pixel
// |w.N| is clamped to >= 1e-3 |w| |N| (grazing incidence keeps a finite footprint).

uniform vec3 u_fpDepthAxis;        // world F / (F.F) (perspective)
flat in vec3 v_objPixelX;          // object-from-world * world pixel step along x
flat in vec3 v_objPixelY;
flat in vec3 v_objToCamera;        // object-from-world * direction towards an ortho camera

void pixelFootprint(vec3 relObj, vec3 Nobj, vec3 relWorld, bool ortho, out vec3 dPx, out vec3 dPy) {
    vec3 w = ortho ? v_objToCamera : relObj;
    float depth = ortho ? 1.0 : dot(relWorld, u_fpDepthAxis);
    float wn = dot(w, Nobj);
    float limit = 1e-3 * length(w) * length(Nobj);
    wn = (wn >= 0.0 ? 1.0 : -1.0) * max(abs(wn), limit);
    vec3 ex = depth * v_objPixelX;
    vec3 ey = depth * v_objPixelY;
    dPx = wn != 0.0 ? ex - w * (dot(ex, Nobj) / wn) : ex;
    dPy = wn != 0.0 ? ey - w * (dot(ey, Nobj) / wn) : ey;
}

// The footprint ellipse of J = [dsx dsy] (metres per output pixel), as the glint methods size
// their cells by it: long-axis radius A = sqrt(lambda_max(J J^T)), short radius |det J| / A
// clamped to >= A / maxAnisotropy, and the long axis's angle theta in radians (0 for a circle).
void footprintEllipse(vec2 dsx, vec2 dsy, float maxAnisotropy, out float major,
                      out float minor, out float theta) {
    float a = dsx.x * dsx.x + dsy.x * dsy.x;
    float b = dsx.x * dsx.y + dsy.x * dsy.y;
    float c = dsx.y * dsx.y + dsy.y * dsy.y;
    float half_ = 0.5 * (a - c);
    major = max(sqrt(0.5 * (a + c) + sqrt(half_ * half_ + b * b)), 1e-30);
    float det = abs(dsx.x * dsy.y - dsx.y * dsy.x);
    minor = max(det / major, major / maxAnisotropy);
    theta = (abs(b) + abs(half_)) == 0.0 ? 0.0 : 0.5 * atan(2.0 * b, a - c);
}

// Triplanar metric coordinates: drop the axis of the largest |N| component (ties: x, y, z).
void surfaceCoords(vec3 P, vec3 Nobj, vec3 dPx, vec3 dPy, out vec2 st, out vec2 dsx, out vec2 dsy) {
    vec3 a = abs(Nobj);
    if (a.x >= a.y && a.x >= a.z) {
        st = P.yz; dsx = dPx.yz; dsy = dPy.yz;
    } else if (a.y >= a.z) {
        st = P.zx; dsx = dPx.zx; dsy = dPy.zx;
    } else {
        st = P.xy; dsx = dPx.xy; dsy = dPy.xy;
    }
}

// The shading point's surface coordinates st and their pixel footprint dsx, dsy (object
// space; arguments as pixelFootprint's, P the object-space point).
void surfaceFootprint(vec3 P, vec3 relObj, vec3 Nobj, vec3 relWorld, bool ortho,
                      out vec2 st, out vec2 dsx, out vec2 dsy) {
    vec3 dPx, dPy;
    pixelFootprint(relObj, Nobj, relWorld, ortho, dPx, dPy);
    surfaceCoords(P, Nobj, dPx, dPy, st, dsx, dsy);
}
