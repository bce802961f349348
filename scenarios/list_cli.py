"""``pigtwin scenarios [--family]``: list the built-in scenarios (or, with ``--family``, the scenario families)
with a one-line description. The pipeline column is always a name: a reference pipeline's name, or the
stem of a pipeline spec file (the file's path is given in the scenario YAML)."""
from __future__ import annotations

from pathlib import Path


def add_arguments(parser) -> None:
    parser.add_argument("--family", action="store_true", help="list scenario families instead")


def pipeline_name(ref) -> str:
    """A scenario's pipeline reference as a name: 'pipelines/x-v1.yaml' -> 'x-v1'; a name stays a name."""
    s = str(ref or "")
    p = Path(s)
    return p.stem if p.suffix in (".yaml", ".yml") else s


def _first_sentence(text) -> str:
    import textwrap

    desc = " ".join(str(text or "").split())
    return textwrap.shorten(desc.split(". ")[0].rstrip("."), 110, placeholder=" ...")


def _rows(folder: Path, key: str):
    import yaml

    rows = []
    for f in sorted(folder.glob("*.yaml")):
        try:
            d = yaml.safe_load(f.read_text()) or {}
        except yaml.YAMLError:
            d = {}
        pipe = d.get("pipeline", "")
        if isinstance(pipe, dict):         # a family draws its pipeline: say what it is made of
            pipe = f"drawn ({pipe.get('inner_diameter_m', '?')} m ID)"
        else:
            pipe = pipeline_name(pipe)
        rows.append((f.stem if key == "id" else str(d.get("family", f.stem)), pipe, _first_sentence(d.get("description"))))
    return rows


def run(args) -> int:
    if args.family:
        from scenarios.family import FAMILIES

        rows, head = _rows(FAMILIES, "family"), "family"
    else:
        from scenarios.spec import LIBRARY

        rows, head = _rows(LIBRARY, "id"), "id"
    w = max([len(r[0]) for r in rows] + [len(head)])
    wp = max([len(r[1]) for r in rows] + [8])
    print(f"{head:<{w}}  {'pipeline':<{wp}}  description")
    for r in rows:
        print(f"{r[0]:<{w}}  {r[1]:<{wp}}  {r[2]}")
    return 0
