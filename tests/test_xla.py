"""hertzflow.xla: a materialised value is the same value, and XLA:CPU keeps the barrier."""
import os

import jax
import jax.numpy as jnp
import jaxlib
import numpy as np
import pytest

from hertzflow import xla


def test_materialize_is_the_identity_for_values_and_derivatives():
    def f(x):
        y = jnp.sin(x) * x
        (z,) = xla.materialize((y,))
        return jnp.exp(z) + z * z

    def g(x):
        y = jnp.sin(x) * x
        return jnp.exp(y) + y * y

    x = jnp.linspace(0.1, 2.0, 7)
    np.testing.assert_array_equal(jax.jit(f)(x), jax.jit(g)(x))
    np.testing.assert_allclose(jax.jvp(f, (x,), (jnp.ones_like(x),))[1],
                               jax.jvp(g, (x,), (jnp.ones_like(x),))[1], rtol=1e-15)
    np.testing.assert_allclose(jax.grad(lambda x: f(x).sum())(x), jax.grad(lambda x: g(x).sum())(x), rtol=1e-15)


@pytest.mark.skipif(not jaxlib.__version__.startswith("0.10.") or os.environ.get("HERTZFLOW_XLA_DEFAULTS") == "0",
                    reason="the XLA:CPU setting is for jaxlib 0.10, unless opted out")
def test_import_keeps_the_barriers_through_xla_cpu_fusion():
    """Without ``--xla_disable_hlo_passes=cse_barrier_expander`` XLA:CPU deletes every barrier before
    fusion and ``materialize`` does nothing; ``import hertzflow`` sets it (unless the user set the flag)."""
    if jax.default_backend() != "cpu":
        pytest.skip("XLA:CPU only")
    assert xla.barriers_kept()
    text = jax.jit(lambda x: jnp.sin(xla.materialize(2.0 * x)) + 1.0).lower(jnp.ones(64)).compile().as_text()
    assert "opt-barrier(" in text


@pytest.mark.skipif(not jaxlib.__version__.startswith("0.10.") or os.environ.get("HERTZFLOW_XLA_DEFAULTS") == "0",
                    reason="the XLA:CPU setting is for jaxlib 0.10, unless opted out")
def test_the_3d_wave_speed_keeps_its_materialised_matrix():
    """The 3D eigenvalue bound reads its symmetric acoustic matrix from memory (1.35x on the 3D granular
    step, docs/performance.md); the 2D bound, one fusion, has no barrier (one there cost 6 %)."""
    if jax.default_backend() != "cpu":
        pytest.skip("XLA:CPU only")
    from hertzflow.bench import CASES, _examples
    from hertzflow.simulation import Simulation

    for case, n, kept in (("granular-3d", 4, True), ("granular-2d", 8, False)):
        base, over = CASES[case]
        sim = Simulation.from_case(_examples() / f"{base}.toml", over(n))
        q = sim.initial_state()
        text = jax.jit(lambda q: sim.eq.wave_speed(q, 0)).lower(q).compile().as_text()
        assert ("opt-barrier(" in text) == kept, case
