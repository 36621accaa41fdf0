"""Regenerate docs/experiments.md: run the shipped experiments, write their tables, the checks
against the targets of the issue, and the figures (copied to docs/figures/experiments/).

    python -m taskqp.experiment.docs [--seeds 5] [--out out/experiments] [--docs docs]
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
from pathlib import Path
from typing import Any

import yaml

from taskqp.experiment.cli import markdown_table, resolve
from taskqp.experiment.config import ExperimentConfig
from taskqp.experiment.report import figures, run_and_report


def _value(document: dict[str, Any], case: str, condition: str, key: str) -> float:
    value = document["aggregate"][case][condition].get(key)
    return math.nan if value is None else float(value)


def _ms(values: list[float]) -> str:
    return ", ".join("–" if math.isnan(d) else f"{d:.0f} ms" for d in values)


def checks(name: str, exp: ExperimentConfig, document: dict[str, Any]) -> list[str]:
    """The issue's 'done when' figures for every condition with an observer, from the aggregates."""
    lines = []
    with_observer = [c.name for c in exp.conditions if any(p.get("type") == exp.observer for p in c.plugins)]
    if name in ("stop_on_contact", "approach_speed"):
        for condition in with_observer:
            delays = [_value(document, c.name, condition, "detection_delay_ms.max") for c in exp.cases]
            peaks = [
                (
                    _value(document, c.name, "observer off", "peak_contact_N"),
                    _value(document, c.name, condition, "peak_contact_N"),
                )
                for c in exp.cases
            ]
            ratios = [f"{off / on:.1f}×" if on > 0 else "no contact" for off, on in peaks]
            impulses = [
                (
                    _value(document, c.name, "observer off", "contact_impulse_Ns"),
                    _value(document, c.name, condition, "contact_impulse_Ns"),
                )
                for c in exp.cases
            ]
            impulse_ratios = [f"{off / on:.1f}×" if on > 0 else "no contact" for off, on in impulses]
            saturated = _ms([_value(document, c.name, condition, "saturation_delay_ms") for c in exp.cases])
            peak_at = _ms([_value(document, c.name, condition, "peak_delay_ms") for c in exp.cases])
            early = sum(_value(document, c.name, condition, "detections_before_contact") for c in exp.cases)
            lines.append(
                f"- **{condition}**: worst detection delay per target "
                f"{', '.join('–' if math.isnan(d) else f'{d:.0f} ms' for d in delays)} (target ≤ 100 ms); "
                f"peak force observer off ÷ {condition}: "
                f"{', '.join(ratios)} (target ≥ 3×); contact impulse observer off ÷ {condition}: "
                f"{', '.join(impulse_ratios)}; "
                f"the peak came {peak_at} and an actuator saturated {saturated} after the first "
                f"contact; detections before the first contact, all targets: {early:.1f} per run"
            )
    elif name == "guided_compliance":
        (case,) = [c.name for c in exp.cases]
        stiff = next((c.name for c in exp.conditions if "stiff" in c.name), None)
        for condition in with_observer:
            if condition == stiff:
                continue
            ratio = (
                _value(document, case, stiff, "push_impulse_Ns")
                / _value(document, case, condition, "push_impulse_Ns")
                if stiff
                else math.nan
            )
            share = 100 * _value(document, case, condition, "detected_share")
            lines.append(
                f"- **{condition}**: pushes detected {share:.1f} % "
                f"(target ≥ 95 %); false detections {_value(document, case, condition, 'false_per_min'):.2f} "
                f"per minute of push-free motion (target ≤ 1); direction correct "
                f"{100 * _value(document, case, condition, 'direction_correct'):.1f} % (target ≥ 95 %); "
                f"push impulse stiff arm ÷ {condition}: {ratio:.2f}× (target ≥ 2×)"
            )
    elif name == "threshold_calibration":
        (case,) = [c.name for c in exp.cases]
        budget = 0.5  # false detections per minute: half the bound, for the spread between seeds
        for kind in dict.fromkeys(p.get("kind", "xgboost") for c in exp.conditions for p in c.plugins):
            rates = sorted(
                (p.get("delta_deg", 2.5), _value(document, case, c.name, "false_per_min"))
                for c in exp.conditions
                for p in c.plugins
                if p.get("type") == exp.observer and p.get("kind", "xgboost") == kind
            )
            within = [delta for delta, rate in rates if rate <= budget]
            lowest = f"{min(within)}°" if within else "none of those tried"
            lines.append(f"- **{kind}**: lowest δ with at most {budget:g} false alarms a minute: {lowest}")
    elif name == "release_transition":
        (case,) = [c.name for c in exp.cases]
        abrupt = next((c.name for c in exp.conditions if "abrupt" in c.name), None)
        for condition in with_observer:
            if condition == abrupt or abrupt is None:
                continue
            figures = [
                (label, _value(document, case, abrupt, key), _value(document, case, condition, key))
                for key, label in (
                    ("release_jump", "peak Δq̈_d per step"),
                    ("release_qddot_peak", "peak |q̈_d|"),
                    ("release_qdot_peak", "peak |q̇_d|"),
                )
            ]
            lines.append(
                f"- **{condition}** against **{abrupt}** at release: "
                + "; ".join(
                    f"{label} {on:.2f} vs {off:.2f} (abrupt ÷ this: {off / on:.1f}×)" if on > 0 else label
                    for label, off, on in figures
                )
                + " (the issue: the transition removes the release jumps)"
            )
    return lines


def section(name: str, exp: ExperimentConfig, document: dict[str, Any], images: list[str], seeds: int) -> str:
    conditions = "\n".join(
        f"- *{c.name}*: "
        + (
            ", ".join(yaml.safe_dump(p, default_flow_style=True, width=1000).strip() for p in c.plugins)
            or "—"
        )
        for c in exp.conditions
    )
    pictures = "\n\n".join(f"![{Path(i).stem}]({i})" for i in images)
    return f"""## {name}

{exp.description}. `etc/experiments/{name}.yaml`, {seeds} seed(s), {exp.duration:g} s of robot time per run,
{len(document["runs"])} runs over Zenoh in {document["wall_s"]:.0f} s of wall time:
`taskqp experiment {name} --seeds {seeds}`.

Conditions (plugins added to the case's motion):

{conditions}

{markdown_table(document, exp.table)}

Against the issue's targets:

{chr(10).join(checks(name, exp, document))}

{pictures}
"""


HEADER = """# Experiments

The paper's two experiments (Bolotnikova et al., Humanoids 2018, Sec. V) as repeatable runs: each run
starts the simulated Pepper as a child process, drives it over Zenoh in lockstep, logs the simulator's
ground truth beside the controller's state, and computes every figure from the log's `interface.truth.*`
columns (`framework/taskqp/experiment/metrics.py`; tested on logs with known numbers in
`tests/experiments/test_metrics.py`). `taskqp experiment NAME [--seeds N] [--out DIR] [--duration S]`
runs one (`NAME`: `stop_on_contact`, `guided_compliance` or a YAML path) and writes `DIR/metrics.json`
(every metric per run and aggregated: means over seeds, detection share and false detections per
minute pooled), one figure per case (seed 0) and the logs (`DIR/seed-S/[CASE/]CONDITION/log.parquet`,
with the scenario played and the robot process's output). `taskqp demo` runs a short version.

What the metrics mean:

- *first contact*: the first row with any contact force on the robot in truth; *detection delay*: from
  there to the first row where the observer flags any monitored joint; *detections before contact*:
  flag onsets before it (after the 0.5 s warm-up); *peak / final contact*: the summed contact force, its
  maximum and its mean over the last 0.25 s; *impulse*: its integral (N·s); *contact to actuator
  saturation*: from the first contact to the first row where a monitored joint's true actuator torque
  reaches its effort limit (from then on the arm presses with all it has, whatever the reaction);
  *contact to peak force*: from the first contact to the peak (0: the impact itself);
  *q_d travel after detection*: the largest |q_d − q_d(detection)| of a monitored joint afterwards (a
  stop that coasts, or an arm that backs off).
- a *push* lasts from its scripted onset to its end; *detected* if a joint is flagged during it or within
  0.1 s after; *false / min*: flag onsets in push-free motion (no push, no contact, not within 0.5 s after
  either) per minute of it; *direction correct*: flagged joint samples during pushes whose residual's
  sign is opposite to the true external joint torque τ_ext = Jᵀf (computed from the true joint angles and
  the push's point and direction), among joints the push loads with at least 0.1 N·m; *within reach*:
  pushes that, at some sample, load a monitored joint with τ_ext ≥ kp·δ (kp: the joint's position gain in
  `etc/sim/pepper.yaml`, δ: the threshold the observer logged), i.e. would deflect a still arm by δ:
  the pushes a threshold on the tracking error can be expected to see; *detected within reach*: the
  share of those detected; *push impulse*: the
  integral of the force the pressing hands really applied (a hand presses in by |F| / 400 N/m, so an arm
  that yields feels less); *displacement*: the push point's travel along the push over the push (the
  arm's own motion averages out over directions uniform on the sphere).
- *release* (from the compliance plugin's `phase.<joint>` log columns): per contact episode, from its
  last contact sample to 0.25 s after the joint is handed back, the peak |q̈_d|, the peak step-to-step
  change of q̈_d and the peak |q̇_d|; medians over episodes.

What bounds the figures (read off the tables below): in `stop_on_contact` the peak force is the
impact itself (*contact to peak force*), and the shoulder roll's actuator reaches its effort limit
before any residual can cross δ (*contact to actuator saturation* against *detection delay*): no
reaction to a detection can lower that peak, and a stop at K_c = 0 holds q_d where it was, past the
back, so the arm presses on at the limit. Yielding (Table I's gains) is what lowers the final force
and the impulse. `approach_speed` ramps the roll instead: slow enough, the residual builds before the
force and the stop lowers the peak, but the detection then comes hundreds of ms after the contact
(the residual grows at the approach speed: δ at 0.05 rad/s takes ~0.7 s); a detection within 100 ms
and a peak 3× lower do not come at one speed. Whatever the approach, the threshold alone needs
kp·δ = 1.05 N·m on the roll (30 N·m/rad × 2°), 39 % of its 2.67 N·m effort limit, before it can act.
In `guided_compliance` a push of 5–20 N in a random direction often loads no joint
by kp·δ (*pushes within reach*): a threshold on the tracking error cannot see it, whatever the model;
the observer's share of the pushes within reach is the figure that speaks of the observer. The push
impulse is bounded by how fast Eq. 1 yields, not by the detection: the raw threshold, which flags
nearly every push within ~40 ms (and the free motion too), lowers it no more than the learned
observers do. A stiffer hold yields faster (`compliance.stiffness` 40–60 1/s²: 1.9–2.1× over seeds
0–9), but then follows every change of r and of the generator's reference as fast, and the release
jumps come back (1.5–6.5 rad/s² per step against 0.3 here).

Regenerate this page (about {minutes} minutes on 2 cores): `python -m taskqp.experiment.docs --seeds 5`.
"""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--out", default="out/experiments")
    parser.add_argument("--docs", default="docs")
    parser.add_argument("--duration", type=float, help="override every experiment's run duration (s)")
    parser.add_argument(
        "--reuse", action="store_true", help="rewrite the page from OUT's metrics.json, no runs"
    )
    args = parser.parse_args(argv)
    docs, out = Path(args.docs), Path(args.out)
    target = docs / "figures" / "experiments"
    target.mkdir(parents=True, exist_ok=True)
    sections, wall = [], 0.0
    for name in (
        "stop_on_contact",
        "approach_speed",
        "threshold_calibration",
        "guided_compliance",
        "release_transition",
    ):
        exp = ExperimentConfig.load(resolve(name))
        if args.duration:
            exp = exp.model_copy(update={"duration": args.duration})
        one_run = name in ("stop_on_contact", "approach_speed")  # exp. 1: one run per target
        seeds = 1 if one_run else args.seeds
        saved = out / name / "metrics.json"
        document = json.loads(saved.read_text()) if args.reuse else run_and_report(exp, seeds, out / name)
        if document is None:
            return 130
        wall += document["wall_s"]
        images = []
        for figure in figures(out / name):
            copy = target / f"{name}-{figure.name}"
            shutil.copyfile(figure, copy)
            images.append(str(copy.relative_to(docs)))
        sections.append(section(name, exp, document, images, seeds))
    from taskqp.registry import registry

    entry = registry("plugins").entry("contact_observer")
    about = (entry.load().__doc__ or "").strip().splitlines()
    provenance = f"\nThe `contact_observer` plugin of these runs: `{entry.target}` from `{entry.provider}`"
    provenance += f" ({about[0]})\n" if about else ".\n"
    text = HEADER.replace("{minutes}", f"{math.ceil(wall / 60)}") + provenance + "\n" + "\n".join(sections)
    (docs / "experiments.md").write_text(text)
    print(f"wrote {docs / 'experiments.md'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
