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
