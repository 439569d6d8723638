"""Many images: find them, measure them in parallel processes, tabulate.

A bad file never stops a batch: it becomes a row with ``ok`` False and its reason.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from .load import IMAGE_SUFFIXES
from .measurement import Measurement

__all__ = ["find_images", "relative_names", "overlay_stems", "measure_many", "measure_folder"]


def find_images(paths, recursive: bool = False) -> list[Path]:
    """Image files named by ``paths`` (files are kept as given, folders are searched).

    Files given explicitly are kept whatever their ending (so a broken or mislabelled
    file is reported, not skipped); in folders, files with an image ending
    (:data:`reposekit.imaging.load.IMAGE_SUFFIXES`) are taken, sorted by name.
    A path that does not exist is kept too, and reported as missing.
    """
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            it = p.rglob("*") if recursive else p.iterdir()
            files = [f for f in it if f.is_file() and f.suffix.lower() in IMAGE_SUFFIXES
                     and not f.name.startswith(".")]
            out.extend(sorted(files))
        else:
            out.append(p)
    return out


def relative_names(paths) -> list[str]:
    """Each path relative to the folder all of them share, with ``/`` between folders.

    ``photos/a/heap.jpg``, ``photos/b/heap.jpg`` give ``a/heap.jpg``, ``b/heap.jpg``: camera
    file names repeat across folders, so a name without its folders would not tell them
    apart. A single image keeps its file name alone.
    """
    parts = [Path(os.path.abspath(os.fspath(p))).parts for p in paths]
    if not parts:
        return []
    common = 0
    dirs = [pp[:-1] for pp in parts]
    while all(len(d) > common for d in dirs) and len({d[common] for d in dirs}) == 1:
        common += 1
    return ["/".join(pp[common:]) for pp in parts]


def overlay_stems(paths) -> list[str]:
    """Overlay names, without ``_overlay.png``, that never collide: the relative name
    (:func:`relative_names`) without its ending, so ``a/heap.jpg`` is drawn to
    ``a/heap_overlay.png`` in a mirrored sub-folder of the overlay folder; where two images
    differ only by their ending (``heap.jpg``, ``heap.png``) the ending stays in the name
    (``heap_jpg_overlay.png``)."""
    rel = relative_names(paths)
    stems = [os.path.splitext(r)[0] for r in rel]
    count = {s: stems.count(s) for s in stems}
    return [s if count[s] == 1 else s + "_" + os.path.splitext(r)[1].lstrip(".").lower()
            for s, r in zip(stems, rel, strict=True)]


def _one(args) -> Measurement:
    path, options, overlay_dir, stem = args
    from .overlay import write_overlay
    from .pipeline import measure_image

    m, img = measure_image(path, **options)
    if overlay_dir is not None:
        try:
            write_overlay(img, m, overlay_dir, name=stem)
        except OSError as exc:
            m.warnings.append(f"overlay not written: {exc}")
    return m


def measure_many(paths, *, jobs: int = 1, progress: bool = False, overlay_dir=None,
                 **options) -> list[Measurement]:
    """Measure every image in ``paths`` (a list of files), in order.

    Parameters
    ----------
    paths : list of path-like
    jobs : int
        Worker processes (1: in this process; 0 or negative: one per CPU).
    progress : bool
        Show a tqdm progress bar on stderr.
    overlay_dir : path-like, optional
        Write each image's overlay there, in sub-folders that mirror the images' own
        below the folder they share (:func:`overlay_stems`): ``a/heap.jpg`` and
        ``b/heap.jpg`` give ``a/heap_overlay.png`` and ``b/heap_overlay.png``.
    **options
        Passed to :func:`reposekit.imaging.measure`.
    """
    from .pipeline import validate_options

    validate_options(**options)  # a usage error surfaces once, here
    paths = [os.fspath(p) for p in paths]
    if overlay_dir is not None:
        Path(overlay_dir).mkdir(parents=True, exist_ok=True)
        overlay_dir = os.fspath(overlay_dir)
    tasks = [(p, options, overlay_dir, stem)
             for p, stem in zip(paths, overlay_stems(paths), strict=True)]
    if jobs is None or jobs <= 0:
        jobs = os.cpu_count() or 1
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(tasks), unit="image", desc="measuring", leave=False)
    results: list[Measurement] = []
    try:
        if jobs == 1 or len(tasks) <= 1:
            for t in tasks:
                results.append(_one(t))
                if bar:
                    bar.update()
        else:
            chunk = max(1, min(8, len(tasks) // (4 * jobs)))
            # (the platform's default start method; under "spawn", as on Windows and
            # macOS, call this from a script guarded by ``if __name__ == "__main__"``)
            with ProcessPoolExecutor(max_workers=min(jobs, len(tasks))) as ex:
                for m in ex.map(_one, tasks, chunksize=chunk):
                    results.append(m)
                    if bar:
                        bar.update()
    finally:
        if bar:
            bar.close()
    return results


def measure_folder(folder, *, recursive: bool = False, jobs: int = 1, progress: bool = False,
                   overlay_dir=None, **options):
    """Measure every image in a folder; one row per image in a pandas DataFrame.

    Columns: ``path``, ``ok``, ``left_deg``, ``right_deg``, ``mean_deg``, their
    standard errors, ``mode``, heap size, ``roll_deg``, ``curved``, rms and R2
    per flank, the toe/middle/top angles per flank, ``refused_flank`` (a flank refused
    while the other was measured alone), ``error`` and ``warnings``
    (see :meth:`Measurement.row`). Options as :func:`measure_many`.
    """
    import pandas as pd

    files = find_images(folder, recursive=recursive)
    ms = measure_many(files, jobs=jobs, progress=progress, overlay_dir=overlay_dir, **options)
    rows = [m.row() for m in ms]
    cols = list(Measurement().row().keys())
    return pd.DataFrame(rows, columns=cols)
