"""``reposekit measure PATH...``: angle of repose of heap images, as a table or JSON."""

from __future__ import annotations

import argparse
import json
import sys

from reposekit.cli.common import EXIT_EXISTS, EXIT_MISSING, EXIT_OK, fail

__all__ = ["register", "run", "format_table"]


def add_measure_options(p: argparse.ArgumentParser) -> None:
    """The options of the measurement steps (shared with ``reposekit demo``)."""
    g = p.add_argument_group("measurement options")
    g.add_argument("--threshold", default="otsu", metavar="METHOD",
                   help="otsu (default), adaptive, or a fixed gray level 0-255")
    g.add_argument("--polarity", choices=("auto", "dark", "light"), default="auto",
                   help="heap darker or lighter than the background (default: auto)")
    g.add_argument("--fit-range", default="auto", metavar="LO,HI",
                   help="heights of each flank fitted, fractions toe..apex (default auto: "
                        "0.2,0.8 above a base line, 0.06,0.9 on a bench scene's straight "
                        "flanks)")
    g.add_argument("--window", choices=("fixed", "search"), default="fixed",
                   help="fixed: use --fit-range; search: the window of best straight fit")
    g.add_argument("--flanks", choices=("auto", "both", "left", "right"), default="auto",
                   help="flanks to measure; auto detects a single slope against a wall")
    g.add_argument("--roi", metavar="X,Y,W,H", help="measure only this rectangle (pixels)")
    g.add_argument("--scale", type=float, metavar="MM_PER_PX",
                   help="millimetres per pixel, to report the heap size in mm")
    g.add_argument("--perspective", metavar="X1,Y1,...,X4,Y4",
                   help="corners of a rectangle in the heap's plane: rectify the view first")
    g.add_argument("--base", choices=("auto", "bottom", "ground"), default="auto",
                   help="how the base line is found (default: auto)")


def options_from_args(args) -> dict:
    return {"threshold": args.threshold, "polarity": args.polarity,
            "fit_range": args.fit_range, "window": args.window, "flanks": args.flanks,
            "roi": args.roi, "scale": args.scale, "perspective": args.perspective,
            "base": args.base}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "measure", help="measure the angle of repose in heap images",
        description="Measure the angle of repose of heaps in images (files or folders). "
                    "Exit status: 0 all measured, 1 some not measured (all reported), 2 bad "
                    "usage or a path that does not exist or holds no image, 3 --csv file "
                    "exists (use --overwrite).")
    p.add_argument("paths", nargs="+", metavar="PATH", help="image files or folders")
    p.add_argument("-r", "--recursive", action="store_true", help="search folders recursively")
    p.add_argument("--json", action="store_true", help="print a JSON list instead of a table")
    p.add_argument("--csv", metavar="FILE", help="also write the table to FILE (atomically)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --csv file")
    p.add_argument("--overlay", metavar="DIR", help="write each image with its fit drawn on it")
    p.add_argument("-j", "--jobs", type=int, default=1, help="parallel processes (default 1)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_measure_options(p)
    p.set_defaults(func=run)


def _fmt(v, nd=2):
    return "-" if v is None else f"{v:.{nd}f}"


#: What the table's columns hold (printed under it).
TABLE_LEGEND = ("left, right, mean: angle of repose (deg); se: standard error of the mean "
                "(deg); toe/mid/top: the angles of the lower, middle and upper third of that "
                "flank's fitted window (deg), to see a curved flank")


def format_table(measurements, truth: dict | None = None, legend: bool = True) -> str:
    """A plain-text table, one line per image (with the truth and errors when given); the
    heap's size in mm when the measurements have a scale; a legend under it."""
    import os

    from reposekit.imaging.batch import relative_names

    scaled = any(m.height_mm is not None for m in measurements)
    head = ["image", "ok", "left", "right", "mean", "se", "mode", "left toe/mid/top",
            "right toe/mid/top"]
    if scaled:
        head += ["height mm", "width mm"]
    if truth is not None:
        head += ["true L", "true R", "err L", "err R"]
    head.append("note")
    # the path below the folder the images share: same-named images in two folders differ
    names = iter(relative_names([m.path for m in measurements if m.path]))
    rows = []
    for m in measurements:
        name = next(names) if m.path else "<array>"
        segs = []
        for side in ("left", "right"):  # each flank in its own column, "-" where none
            vals = [m.segment(side, part) for part in ("toe", "middle", "top")]
            segs.append("/".join(_fmt(v, 1) for v in vals) if any(
                v is not None for v in vals) else "-")
        notes = (["curved"] if m.curved else []) + [f"{side} flank refused"
                                                    for side in m.refused_flanks]
        note = m.error if not m.ok else ", ".join(notes)
        r = [name, "yes" if m.ok else "NO", _fmt(m.left_deg), _fmt(m.right_deg),
             _fmt(m.mean_deg), _fmt(m.mean_se_deg), m.mode or "-", *segs]
        if scaled:
            r += [_fmt(m.height_mm, 1), _fmt(m.width_mm, 1)]
        if truth is not None:
            t = truth.get(os.path.basename(m.path or ""), {})
            tl, tr = t.get("left_deg"), t.get("right_deg")
            el = None if tl is None or m.left_deg is None else m.left_deg - tl
            er = None if tr is None or m.right_deg is None else m.right_deg - tr
            r += [_fmt(tl), _fmt(tr), _fmt(el), _fmt(er)]
        r.append(note or "")
        rows.append(r)
    # every column left-aligned under its header, two spaces apart, the rule as wide
    widths = [max(len(str(x)) for x in col) for col in zip(head, *rows, strict=True)]
    line = "  ".join
    lines = [line(str(x).ljust(w) for x, w in zip(head, widths, strict=True)).rstrip(),
             line("-" * w for w in widths)]
    lines += [line(str(x).ljust(w) for x, w in zip(r, widths, strict=True)).rstrip()
              for r in rows]
    if legend:
        lines += ["", TABLE_LEGEND]
    return "\n".join(lines)


def write_csv(path, measurements) -> None:
    import pandas as pd

    from reposekit.imaging.measurement import Measurement
    from reposekit.io import atomic_write_text

    cols = list(Measurement().row().keys())
    df = pd.DataFrame([m.row() for m in measurements], columns=cols)
    atomic_write_text(path, df.to_csv(index=False))


def check_jobs(command: str, jobs: int) -> int | None:
    """``--jobs`` must be a count of processes: exit 2 otherwise."""
    if jobs < 1:
        return fail(command, f"--jobs must be >= 1, got {jobs}")
    return None


def run(args) -> int:
    from pathlib import Path

    from reposekit.imaging import find_images, measure_many, validate_options
    from reposekit.io import refuse_overwrite, to_jsonable

    options = options_from_args(args)
    try:
        validate_options(**options)
    except ValueError as exc:
        return fail("measure", str(exc))
    bad = check_jobs("measure", args.jobs)
    if bad is not None:
        return bad
    missing = [p for p in args.paths if not Path(p).exists()]
    if missing:
        return fail("measure", f"no such file or folder: {', '.join(missing)}")
    if args.csv:
        try:
            refuse_overwrite(args.csv, args.overwrite)
        except FileExistsError as exc:
            return fail("measure", str(exc), EXIT_EXISTS)
    files = find_images(args.paths, recursive=args.recursive)
    if not files:
        hint = "" if args.recursive else " (sub-folders are searched with --recursive)"
        return fail("measure", f"no image files in {', '.join(args.paths)}{hint}")
    progress = not args.no_progress and len(files) > 1 and sys.stderr.isatty()
    ms = measure_many(files, jobs=args.jobs, progress=progress, overlay_dir=args.overlay,
                      **options)
    if args.json:
        print(json.dumps(to_jsonable([m.to_dict() for m in ms]), indent=2))
    else:
        print(format_table(ms))
    if args.csv:
        write_csv(args.csv, ms)
    failed = [m for m in ms if not m.ok]
    if failed:
        print(f"reposekit measure: {len(failed)} of {len(ms)} image(s) not measured",
              file=sys.stderr)
        return EXIT_MISSING
    return EXIT_OK
