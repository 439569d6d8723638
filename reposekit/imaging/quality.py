"""Step 8: the quality gate.

The pipeline never returns a confident wrong number: each check below either fails
the measurement (``ok: false`` with the reason) or adds a warning. Thresholds are
collected in :data:`DEFAULT_LIMITS` so a lab can tighten them.
"""

from __future__ import annotations

__all__ = ["DEFAULT_LIMITS", "MeasureError", "check_image", "check_region", "check_flank"]

DEFAULT_LIMITS = {
    "min_contrast": 12.0,        # gray levels between the 5th and 95th percentile
    "min_height_px": 20.0,       # heap height at working resolution
    "min_points": 25,            # profile points in a fitted window
    "max_rel_rms": 0.08,         # fit rms over heap height: fail above
    "warn_rel_rms": 0.03,        # ... warn above
    "min_r2": 0.80,              # fail below
    "warn_r2": 0.97,             # warn below (straight flanks give > 0.99)
    "min_angle_deg": 3.0,        # flatter than this is no heap
    "max_angle_deg": 75.0,
    "max_area_fraction": 0.92,   # a region filling the frame is not a heap on a base
    "curved_deg": 3.0,           # upper- minus lower-half angle that makes a flank "curved"
    "curved_t": 3.0,             # ... when also this many standard errors
    "bend_range": (0.1, 0.9),    # heights (fractions of the flank) of that comparison
    "max_roll_deg": 10.0,
    "warn_roll_deg": 5.0,
    "max_base_disagree_deg": 1.0,  # base line vs the level edges: refuse above (bands), warn
    "max_base_edge_lean_deg": 1.5,  # ... vs a single level edge (no bands): refuse above
    "max_toe_tilt_deg": 2.0,       # line through the toes vs the level edges: warn above
    "max_toe_above_base": 0.1,     # a flank leaving its line this high above the base: refuse
    "max_scene_rel_rms": 0.03,     # a heap read from a bench scene: a flank this rough, refuse
    "max_scene_se_deg": 0.4,       # ... or its angle this uncertain (line fit's se), refuse
    "min_scene_edge_step": 3.0,    # ... its outline's step from the bands, in their noise
    "max_scene_weak_edge": 0.3,    # ... weaker than that, or left out, along more: refuse
    "max_scene_texture_only": 0.5,  # ... of the bands' colour (texture alone) along more: refuse
    "min_scene_half_fitted": 0.2,  # ... its line resting on less of a window half: refuse
    "min_scene_upper_fitted": 0.5,  # ... or on less of the upper half (near the apex): refuse
    "max_scene_bend_deg": 10.0,    # ... its halves this far apart in angle ...
    "max_scene_bend_t": 8.0,       # ... and by this many standard errors: refuse
    "max_scene_lone_se_deg": 0.3,  # the other flank refused: this one stands alone only below
    "warn_left_out": 0.2,          # ... stretches left out of a flank's fit: warn above
    "min_threshold_edge": 0.07,    # the gray threshold's outline: image change per px there,
    "max_threshold_off_edge": 0.3,  # ... over the contrast, below that along more: refuse
}


class MeasureError(ValueError):
    """Raised inside the pipeline when an image cannot be measured; becomes ``error``."""


def check_image(contrast: float, limits: dict) -> None:
    if contrast < limits["min_contrast"]:
        raise MeasureError(f"the image is nearly uniform (gray levels span only {contrast:.0f} "
                           "of 255): there is no heap to measure")


def check_region(region, image_shape, limits: dict, scale: float) -> list[str]:
    """Checks on the heap region; returns warnings, raises :class:`MeasureError`."""
    if region is None:
        raise MeasureError("no heap found: the binary image has no foreground region")
    if region.area_fraction > limits["max_area_fraction"]:
        raise MeasureError(f"the region taken as the heap fills {region.area_fraction:.0%} of the "
                           "image: no heap stands out from the background (check --polarity "
                           "or --threshold)")
    if region.touches["top"]:
        raise MeasureError("the heap touches the top image border: its apex is cut off or the "
                           "background was taken for the heap (check --polarity/--roi)")
    warnings = []
    if region.area_fraction < 0.005:
        warnings.append(f"the heap covers only {region.area_fraction:.1%} of the image")
    return warnings


def check_flank(side: str, fit, height_px: float, limits: dict) -> tuple[str | None, list[str]]:
    """Checks on one flank fit: ``(failure reason or None, warnings)``."""
    warnings = []
    if fit.n < limits["min_points"]:
        return (f"the {side} flank has only {fit.n} contour points in its fitting window "
                f"(need {limits['min_points']}): the heap is too small in the image"), warnings
    rel = fit.rms_px / max(height_px, 1e-9)
    ang = abs(fit.angle_deg)
    if ang < limits["min_angle_deg"] or ang > limits["max_angle_deg"]:
        return (f"the {side} flank's angle {ang:.1f} deg is implausible for a heap "
                f"(outside {limits['min_angle_deg']:g}-{limits['max_angle_deg']:g} deg)"), warnings
    if rel > limits["max_rel_rms"] or (fit.r2 == fit.r2 and fit.r2 < limits["min_r2"]):
        return (f"poor straight-line fit on the {side} flank (rms {fit.rms_px:.1f} px = "
                f"{rel:.1%} of the heap height, R2 {fit.r2:.3f}): the contour is not a slope"), \
            warnings
    if rel > limits["warn_rel_rms"]:
        warnings.append(f"{side} flank is rough: fit rms {rel:.1%} of the heap height")
    if fit.r2 == fit.r2 and fit.r2 < limits["warn_r2"]:
        warnings.append(f"{side} flank fit R2 is only {fit.r2:.3f}")
    return None, warnings
