"""`usdsparkle view`: the interactive preview. `session` holds the state and edit logic (no
UI), `script` runs `--script` steps against it, `freecam` is the free camera, `app` is the
window (moderngl-window + Dear ImGui, the `view` extra)."""
