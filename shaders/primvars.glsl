// UsdPreviewSurface inputs fed per vertex by UsdPrimvarReader nodes: up to PV_SLOTS vec4
// varyings holding the inputs' components at the PV_<INPUT> offsets (render/primvars.py).
in vec4 v_pv0;
#if PV_SLOTS > 1
in vec4 v_pv1;
#endif
#if PV_SLOTS > 2
in vec4 v_pv2;
#endif
#if PV_SLOTS > 3
in vec4 v_pv3;
#endif

float primvarScalar(int at) {
    int slot = at / 4;
    int lane = at - 4 * slot;
    vec4 v = v_pv0;
#if PV_SLOTS > 1
    if (slot == 1) v = v_pv1;
#endif
#if PV_SLOTS > 2
    if (slot == 2) v = v_pv2;
#endif
#if PV_SLOTS > 3
    if (slot == 3) v = v_pv3;
#endif
    return v[lane];
}

vec3 primvarColor(int at) {
    return vec3(primvarScalar(at), primvarScalar(at + 1), primvarScalar(at + 2));
}
