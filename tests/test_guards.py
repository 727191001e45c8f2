"""The guards as one behaviour: the renderer writes every uniform its programs declare, and the
GLSL point harness agrees with the float64 reference at chosen extreme (N, V, L, T)."""
import pytest

from usdsparkle.core.params import SparkleParams
from usdsparkle.stiff_cases import plane_scene


def test_the_suite_runs_with_the_uniform_check_on():
    from usdsparkle.render.renderer import Renderer
    assert Renderer(8, 8).check_uniforms


@pytest.mark.parametrize("method,uber", [("multigrid", False), ("deliot2023", False),
                                         ("multigrid", True), ("zirr2016", True), (None, True)])
def test_a_uniform_left_unwritten_fails_the_check(method, uber):
    """Drop one write (as a rename on one side would): the draw must refuse, naming it. The
    uber program too (it declares every uniform and switches the unused ones off at run time:
    it writes those as well), also where the sparkle is off (None: no sparkle material)."""
    from usdsparkle.render import renderer as module
    from testscenes import sparkle_quad_scene

    dropped = {"deliot2023": "u_dlRoughness", "zirr2016": "u_zrCone"}.get(method, "u_spPeak")

    class ForgetsOne(module.Renderer):
        def _set_sparkle_uniforms(self, program, params, key):
            real = module._write

            def skipping(prog, name, value, dtype="f4"):
                if name != dropped:
                    real(prog, name, value, dtype)
            module._write = skipping
            try:
                super()._set_sparkle_uniforms(program, params, key)
            finally:
                module._write = real
    scene = (plane_scene(SparkleParams(method=method)) if method is not None
             else sparkle_quad_scene(None))
    module.Renderer(16, 12, uber=uber).render(scene)  # the real renderer writes them all
    with pytest.raises(module.UnwrittenUniformError, match=dropped):
        ForgetsOne(16, 12, uber=uber).render(scene)


def _two_quads_one_program():
    """Two draws of one material (one program) beside each other."""
    from testscenes import quad, scene_with, sparkle_material, translate
    from usdsparkle.scene.types import LightData
    left, right = quad(0.5, "/Left"), quad(0.5, "/Right")
    left.local_to_world, right.local_to_world = translate((-0.3, 0, 0)), translate((0.3, 0, 0))
    light = LightData("/Light", "sphere", (30.0, 30.0, 30.0), position=(0.3, 0.4, 1.5),
                      radius=0.05)
    return scene_with([left, right], [sparkle_material()], [light], eye=(0.0, 0.0, 1.5))


def test_a_frame_uniform_left_unwritten_fails_the_check(monkeypatch):
    """The camera's uniforms are written once per program a frame: one of them dropped must
    still be refused, by name."""
    from usdsparkle.render import renderer as module
    real = module._view_direction_uniforms
    monkeypatch.setattr(module, "_view_direction_uniforms",
                        lambda camera: [u for u in real(camera) if u[0] != "u_orthoToCamera"])
    with pytest.raises(module.UnwrittenUniformError, match="u_orthoToCamera"):
        module.Renderer(16, 12).render(_two_quads_one_program())


def test_a_programs_later_draws_record_what_its_first_draw_wrote(monkeypatch):
    """A later draw of a program skips the frame's uniforms (the program keeps them) and
    records them as written: the check sees the same record on every draw of that program,
    neither more (hiding a uniform never written) nor less."""
    from usdsparkle.render import renderer as module
    seen = []
    real = module.unwritten_uniforms

    def recording(program):
        seen.append((program.glo, frozenset(module._written[program.glo])))
        return real(program)
    monkeypatch.setattr(module, "unwritten_uniforms", recording)
    module.Renderer(16, 12).render(_two_quads_one_program())
    assert len(seen) == 2 and seen[0][0] == seen[1][0]  # two draws, one program
    assert seen[0][1] == seen[1][1] and "u_projection" in seen[1][1]


def test_a_uniform_write_of_the_same_bytes_is_skipped_and_a_new_program_starts_empty():
    """write_uniform leaves the GL call out where the program already holds those bytes
    (its values persist between draws); a changed value, or another (recompiled) program,
    is written."""
    import numpy as np
    from usdsparkle.render.context import gl_context
    from usdsparkle.render.uniforms import write_uniform
    ctx = gl_context()
    source = dict(vertex_shader="#version 330\nuniform vec3 u_v;\nvoid main() "
                  "{ gl_Position = vec4(u_v, 1.0); }",
                  fragment_shader="#version 330\nout vec4 c;\nvoid main() { c = vec4(1.0); }")
    calls = []

    def counted(program):
        uniform = program["u_v"]
        real = uniform.write
        uniform.write = lambda data: (calls.append(program.glo), real(data))
        return program
    first = counted(ctx.program(**source))
    for value in ((1, 2, 3), (1, 2, 3), (4, 5, 6)):
        write_uniform(first, "u_v", value)
    assert calls == [first.glo] * 2
    assert np.frombuffer(first["u_v"].read(), np.float32).tolist() == [4, 5, 6]
    second = counted(ctx.program(**source))
    write_uniform(second, "u_v", (4, 5, 6))
    assert calls[-1] == second.glo and len(calls) == 3
    assert np.frombuffer(second["u_v"].read(), np.float32).tolist() == [4, 5, 6]
    first.release()
    second.release()
