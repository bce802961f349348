"""``pigtwin pipeline build SPEC.yaml --out DIR``: mesh, URDF, centreline and labels from a spec.

Light at import (the CLI imports every subcommand module to build its parser).
"""
from __future__ import annotations


def add_arguments(parser) -> None:
    parser.add_argument("spec", metavar="SPEC.yaml", help="pipeline centreline spec (see pipelines/README.md)")
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")


def run(args) -> int:
    from navcore.schema import check_out_dir

    from .pipeline import load_spec
    from .pipeline_mesh import build_pipeline

    load_spec(args.spec)                 # a bad spec is refused before the folder is touched
    check_out_dir(args.out)
    m = build_pipeline(args.spec, args.out)
    print(f"{m['name']}: {m['length_m']:.3f} m, {m['n_bends']} bends, {m['n_welds']} welds, "
          f"{m['n_friction_zones']} friction zones, {len(m['sections'])} sections, "
          f"{m['n_triangles']} triangles -> {args.out}")
    return 0
