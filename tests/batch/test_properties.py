"""Property tests: random and mutated batch configs and sidecars give a valid config or a clean error.

"Clean" means a :class:`BatchConfigError` or :class:`YamlError` (both ``ValueError``)
whose every line names a file -- never another exception, never a traceback.
"""

from __future__ import annotations

import copy

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flatscan.batch.config import ENTRY_KEYS, TOP_KEYS, BatchConfig, BatchConfigError, load_batch_config
from flatscan.batch.inputs import check_inputs
from flatscan.config.loader import YamlError
from flatscan.config.settings import SETTINGS_KEYS
from flatscan.sources.range.sidecar import KEYS as SIDECAR_KEYS

SIDECAR = {"range": "range.exr", "texture": "texture.png", "camera": {"pixel_pitch": [0.002, 0.002]},
           "invalid": {"zero": True, "max_depth": 2.0}, "roi": {"rows": [0, 10], "cols": [0, 10]}}
VALID = {
    "scans": ["scans/a", {"path": "scans/b", "name": "bee", "camera": {"pixel_pitch": [0.001, 0.001]},
                          "landmarks": {"grid": 5}, "refine": "smacof"},
              {"path": "bare", "sidecar": {"range": "r.exr", "camera": {"fx": 5, "fy": 5, "cx": 1, "cy": 1}}}],
    "out": "out",
    "executor": {"type": "serial", "workers": 2},
    "defaults": {"landmarks": {"grid": [6, 6]}, "geodesic": {"method": "fmm"}, "smacof": {"tol": 1e-3},
                 "texture": {"pixel_size": "auto", "max_size": 512}, "chessboard": {"square": 0.01},
                 "metrics": {"pair_samples": 100, "seed": 1}, "outputs": ["all"]},
}

NESTED = ["fx", "fy", "cx", "cy", "pixel_pitch", "zero", "min_depth", "max_depth", "rows", "cols", "grid",
          "method", "max_iter", "tol", "pixel_size", "scale", "max_size", "square", "image", "pair_samples",
          "seed", "type", "workers", "address", "jump_factor", "max_vertices"]
WORDS = ["yes", "no", "on", "off", "1e-3", "0x1f", "010", ".inf", "-.inf", ".nan", "~", "null", "auto", "all",
         "dask", "serial", "processes", "fmm", "dijkstra", "smacof", "none", "landmark", "bilinear", "z", "ray",
         "scans/*/", "scans/a", "scans/b", "bare", "scans/a/scan.yaml", "range.exr", "out", "tcp://h:1", "h:80",
         ".x", "a/b", "summary.csv", "*", "scans/[ab]", "Z"]

scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-(10 ** 6), 10 ** 20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(alphabet="ab*/?[]. -_:", max_size=10), st.sampled_from(WORDS))
keys = st.one_of(st.sampled_from(TOP_KEYS + ENTRY_KEYS + NESTED + SETTINGS_KEYS),
                 st.text("abcdehklmnoprst_", max_size=9), st.integers(-3, 3), st.none(), st.booleans())
values = st.recursive(scalars, lambda ch: st.lists(ch, max_size=4) | st.dictionaries(keys, ch, max_size=4),
                      max_leaves=16)

PROPS = settings(max_examples=150, deadline=None, database=None,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    root = tmp_path_factory.mktemp("props")
    for name in ("a", "b"):
        (root / "scans" / name).mkdir(parents=True)
        (root / "scans" / name / "scan.yaml").write_text(yaml.safe_dump(SIDECAR))
    (root / "bare").mkdir()
    return root


def outcome(path):
    """Load a config; a valid one is returned, a clean error returned as such; anything else raises."""
    try:
        cfg = load_batch_config(path)
    except BatchConfigError as exc:
        lines = str(exc).splitlines()
        assert lines and len(lines) == len(exc.items)
        for line, (source, problem) in zip(lines, exc.items):
            assert (source and line.startswith(source)) or (not source and ".yaml" in line), line
            assert problem.message
        return exc
    except YamlError as exc:
        assert str(exc).startswith(str(path)), exc
        return exc
    assert isinstance(cfg, BatchConfig)
    assert len({j.name for j in cfg.scans}) == len(cfg.scans)
    for problems in check_inputs(cfg).values():  # header checks never crash either
        assert all(isinstance(p, str) and p for p in problems)
    return cfg


def _steps(doc):
    """Every (parent, key) pair in a parsed document."""
    out = []
    stack = [doc]
    while stack:
        node = stack.pop()
        items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
        for k, v in list(items):
            out.append((node, k))
            stack.append(v)
    return out


@st.composite
def mutated(draw, base):
    doc = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 4))):
        steps = _steps(doc)
        if not steps:
            break
        parent, key = draw(st.sampled_from(steps))
        action = draw(st.sampled_from(["replace", "delete", "insert", "retype"]))
        if action == "replace":
            parent[key] = draw(values)
        elif action == "delete":
            del parent[key]
        elif action == "insert" and isinstance(parent, dict):
            parent[draw(keys)] = draw(values)
        elif action == "insert":
            parent.insert(draw(st.integers(0, len(parent))), draw(values))
        else:  # the same value as a string, a list or a mapping
            v = parent[key]
            parent[key] = draw(st.sampled_from([str(v), [v], {"value": v}]))
    return doc


def dump(doc) -> str:
    return yaml.safe_dump(doc, sort_keys=False, allow_unicode=True)


def test_the_unmutated_config_is_valid(root):
    (root / "batch.yaml").write_text(dump(VALID))
    cfg = outcome(root / "batch.yaml")
    assert isinstance(cfg, BatchConfig) and [j.name for j in cfg.scans] == ["a", "bee", "bare"]


@PROPS
@given(text=st.text(max_size=300))
def test_random_text(root, text):
    path = root / "random.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass") if text.isprintable() else \
        path.write_bytes(text.encode("utf-8", "surrogatepass"))
    outcome(path)


@PROPS
@given(lines=st.lists(st.sampled_from(
    ["scans:", "  - scans/a", "  - path: scans/b", "    name: x", "    camera: {fx: 1}", "out: out", "out: no",
     "executor: dask", "executor: {type: serial}", "defaults:", "  landmarks: {grid: 5}", "  landmark: 3",
     "  refine: yes", "  smacof: {tol: 1e-3}", "scans: [scans/*/]", "- a", "key: &a [*a]", "  - {path: bare}",
     "    sidecar: {range: r.exr}", "  - scans/a", "\tbad", "x: y: z", "'", "? [a]\n: b", "out: 1_000"]),
    max_size=12))
def test_random_yaml_lines(root, lines):
    path = root / "lines.yaml"
    path.write_text("\n".join(lines) + "\n")
    outcome(path)


@PROPS
@given(doc=values)
def test_random_documents(root, doc):
    path = root / "doc.yaml"
    path.write_text(dump(doc))
    outcome(path)


@PROPS
@given(doc=mutated(VALID))
def test_mutated_configs(root, doc):
    path = root / "mutated.yaml"
    path.write_text(dump(doc))
    outcome(path)


@PROPS
@given(sidecar=mutated(SIDECAR), entry=st.sampled_from(["file", "inline", "override"]))
def test_mutated_sidecars(root, sidecar, entry):
    folder = root / "scans" / "m"
    folder.mkdir(exist_ok=True)
    if entry == "file":
        (folder / "scan.yaml").write_text(dump(sidecar))
        doc = {"scans": ["scans/m"], "out": "out"}
    elif entry == "inline":
        (folder / "scan.yaml").unlink(missing_ok=True)
        doc = {"scans": [{"path": "scans/m", "sidecar": sidecar}], "out": "out"}
    else:  # the mutated keys as overrides over a valid scan.yaml
        (folder / "scan.yaml").write_text(dump(SIDECAR))
        over = {k: v for k, v in sidecar.items() if k in SIDECAR_KEYS} if isinstance(sidecar, dict) else {}
        doc = {"scans": [{"path": "scans/m", **over}], "out": "out"}
    path = root / "sidecar-batch.yaml"
    path.write_text(dump(doc))
    outcome(path)
