"""The documentation site cannot rot.

* the generated pages (home page from the README, example pages, case-file
  reference, Python API, the examples part of the nav) are what
  ``docs/gen_reference.py`` writes from the code now;
* ``mkdocs build --strict`` succeeds (every link, anchor, image and nav entry
  resolves), run as a subprocess so that its warnings are its own;
* the worked example of ``docs/energy-law.md`` runs as printed, and its
  pressure and sound speed agree with finite differences of its energy.
"""
from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _gen():
    spec = importlib.util.spec_from_file_location("gen_reference", DOCS / "gen_reference.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_generated_pages_are_current():
    stale = _gen().stale()
    assert not stale, (
        f"generated documentation is out of date: {', '.join(stale)}; "
        "run `python docs/gen_reference.py` and commit the result"
    )


def test_every_example_has_a_page_in_the_nav():
    nav = (ROOT / "mkdocs.yml").read_text()
    for case in sorted((ROOT / "examples").glob("*.toml")):
        assert (DOCS / "examples" / f"{case.stem}.md").exists(), case.name
        assert f"examples/{case.stem}.md" in nav, case.name


def test_mkdocs_build_strict(tmp_path):
    pytest.importorskip("mkdocs", reason="install the test extra: pip install -e '.[test]'")
    site = tmp_path / "site"
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHONWARNINGS")}
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--config-file", str(ROOT / "mkdocs.yml"),
         "--site-dir", str(site)],
        cwd=ROOT, capture_output=True, text=True, timeout=120, env=env,
    )
    assert proc.returncode == 0, f"mkdocs build --strict failed:\n{proc.stdout}\n{proc.stderr}"
    assert "WARNING" not in proc.stderr, proc.stderr
    for page in ["index.html", "theory/index.html", "verification/index.html", "performance/index.html",
                 "reference/case-file/index.html", "reference/api/index.html", "energy-law/index.html",
                 "examples/index.html"]:
        assert (site / page).exists(), page
    for case in (ROOT / "examples").glob("*.toml"):
        assert (site / "examples" / case.stem / "index.html").exists(), case.name
    assert (site / "figures" / "riemann_1d.png").exists()
    assert not list(site.rglob("*.py")), "python sources copied into the site"
    # the reference documents every key of the schema
    html = (site / "reference" / "case-file" / "index.html").read_text()
    from hertzflow.io.config import CaseConfig, GridConfig, HertzMaterialConfig, SignalConfig

    for model in (CaseConfig, GridConfig, HertzMaterialConfig, SignalConfig):
        for key in model.model_fields:
            assert f"<code>{key}</code>" in html, f"{model.__name__}.{key} missing from the case-file reference"


def _python_blocks(page: Path) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", page.read_text(), flags=re.S | re.M)


def test_energy_law_page_runs(monkeypatch):
    import jax.numpy as jnp

    from hertzflow.materials import MATERIALS, thermo

    blocks = _python_blocks(DOCS / "energy-law.md")
    assert len(blocks) >= 3
    code = "\n".join(blocks)
    assert "@register_material(" in code and "@pytree_dataclass" in code and "def cold_energy(self, v)" in code
    monkeypatch.chdir(ROOT)  # the page runs examples/riemann_1d.toml from a clone
    module = types.ModuleType("energy_law_example")  # a real module, as a user's script would be
    monkeypatch.setitem(sys.modules, module.__name__, module)
    ns = module.__dict__
    try:
        for block in blocks:  # dont_inherit: not this file's `from __future__ import annotations`
            exec(compile(block, str(DOCS / "energy-law.md"), "exec", dont_inherit=True), ns)
        law, rho, p, c2 = ns["law"], np.asarray(ns["rho"]), np.asarray(ns["p"]), np.asarray(ns["c2"])
        assert MATERIALS["power_law"] is ns["PowerLaw"]
        assert "ds" in ns and np.all(np.isfinite(ns["ds"].pressure.values))

        # finite differences of the energy itself, independent of the autodiff in thermo
        def e(v):
            return np.asarray(law.cold_energy(jnp.asarray(v)))

        def p_fd(r):
            v = 1.0 / r
            h = 1e-6 * v
            return -(e(v + h) - e(v - h)) / (2 * h)

        h = 1e-6 * rho
        c2_fd = (p_fd(rho + h) - p_fd(rho - h)) / (2 * h)
        np.testing.assert_allclose(p, p_fd(rho), rtol=1e-6)
        np.testing.assert_allclose(c2, c2_fd, rtol=1e-5)
        # the library's own derivative agrees too
        np.testing.assert_allclose(np.asarray(thermo.cold_pressure(law, jnp.asarray(rho))), p, rtol=1e-13)
    finally:
        MATERIALS.pop("power_law", None)
