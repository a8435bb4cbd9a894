"""`bha identify`: fit the full model's parameters to a recorded bag."""
from __future__ import annotations

import argparse
import datetime
import json
import math
import time
from pathlib import Path

from bha_ros.cli_args import add_quiet
from bha_ros.errors import BhaError

_EPILOG = """examples:
  bha identify run1 --config config/arm.yaml --fit bellows_offset effective_area --out fitted.yaml
  bha identify run1 --config config/arm.yaml --fit bellows_offset effective_area damping valve_time_constant \\
      --out fitted.yaml --plot out/identify --workers 2
  bha identify run1 --config config/arm.yaml --fit damping --out fitted.yaml --dask tcp://127.0.0.1:8786

The fitted config keeps every line of --config but the fitted values, whose source says
"identified from BAG on DATE"; beside it, <out>_simulator.yaml runs the simulator on it.
See docs/identification.md."""


def register(subparsers) -> None:
    from bha_ros.identify.parameters import FITTABLE

    p = subparsers.add_parser(
        "identify", formatter_class=argparse.RawDescriptionHelpFormatter,
        help="fit the full model's parameters to a recorded bag (nonlinear least squares)",
        description="Fit the named parameters of the full model to the pressures and tip poses (or bellows\n"
                    "lengths) of a bag recorded with `bha excite`: the valve lag to the measured pressures,\n"
                    "the static parameters to the settled holds of the staircase, the dynamic ones to the\n"
                    "time responses. Reports RMS errors before and after, standard errors, and the\n"
                    "parameters the data cannot identify (their values are not written).\n\nparameters:\n"
                    + "\n".join(f"  {f.name:<20} {f.stage:<8} {f.description}" for f in FITTABLE.values()),
        epilog=_EPILOG)
    p.add_argument("bag", help="bag directory (or .mcap file)")
    p.add_argument("--config", required=True, metavar="PATH",
                   help="starting model config (model: full), e.g. config/arm.yaml")
    p.add_argument("--fit", nargs="+", required=True, metavar="NAME", help="parameters to fit (see above)")
    p.add_argument("--out", required=True, metavar="YAML", help="fitted model config to write (must not exist)")
    p.add_argument("--plot", metavar="DIR", help="write predicted-vs-measured plots to DIR")
    p.add_argument("--workers", type=int, metavar="N", help="local worker processes (default: the CPU count)")
    p.add_argument("--dask", metavar="ADDRESS", help="run the model evaluations on this Dask scheduler instead")
    p.add_argument("--namespace", default="bha", help="namespace of the recorded topics (default bha)")
    p.add_argument("--measure", choices=("tip", "lengths"), default="tip",
                   help="fit to tip positions (default) or to the bellows lengths of arm_state")
    p.add_argument("--pose-topic", metavar="TOPIC",
                   help="PoseStamped topic of the tip, e.g. from motion capture (default <namespace>/tip_pose)")
    p.add_argument("--noise-mm", type=float, default=1.0, metavar="MM",
                   help="measurement noise, one sigma, mm (default 1): scales residuals and standard errors")
    p.add_argument("--pressure-noise-kpa", type=float, default=1.0, metavar="KPA",
                   help="pressure sensor noise, one sigma, kPa (default 1)")
    p.add_argument("--max-error", type=float, default=10.0, metavar="PERCENT",
                   help="largest relative standard error of an identifiable parameter, %% (default 10)")
    p.add_argument("--dynamic-seconds", type=float, default=30.0, metavar="S",
                   help="at most this much of the time responses is simulated per evaluation (default 30)")
    p.add_argument("--elements", type=int, metavar="N",
                   help="FE elements per bellows for the fit (default: the config's; fewer is faster, coarser)")
    p.add_argument("--simulator-config", metavar="PATH",
                   help="simulator params file with the starting valve values (default: the installed "
                        "config/simulator.yaml)")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object")
    add_quiet(p)
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from bha_ros.config_file import Section
    from bha_ros.identify import config_out
    from bha_ros.identify.evaluators import make_evaluator
    from bha_ros.identify.parameters import check_names
    from bha_ros.identify.pipeline import Options, identify, with_mesh
    from bha_ros.identify.recording import read_recording
    from bha_ros.model.full.config import params_from_config
    from bha_ros.progress import plain_warnings, say

    started = time.monotonic()
    fits = check_names(args.fit)
    if args.dask is not None and args.workers is not None:
        raise BhaError("give --workers or --dask, not both (the Dask cluster has its own workers)")
    out = Path(args.out)
    if out.exists():
        raise BhaError(f"--out {out} exists already; choose another name (a fitted config is never overwritten)")
    if not out.parent.is_dir():
        raise BhaError(f"--out {out}: folder {out.parent} does not exist")
    for name, value in (("--noise-mm", args.noise_mm), ("--pressure-noise-kpa", args.pressure_noise_kpa),
                        ("--max-error", args.max_error), ("--dynamic-seconds", args.dynamic_seconds)):
        if not (math.isfinite(value) and value > 0):
            raise BhaError(f"{name} {value} not allowed: must be a number > 0")
    if args.elements is not None and not 1 <= args.elements <= 20:
        raise BhaError(f"--elements {args.elements} not allowed: must be 1..20")
    root = Section.from_file(args.config)
    if root.string("model", allowed=("paper", "full")) != "full":
        raise BhaError(f"--config {args.config}: identification fits the full model; give a `model: full` config")
    start = with_mesh(params_from_config(root), args.elements)
    sim_config = Path(args.simulator_config) if args.simulator_config else _installed_simulator_config()
    start_valve = config_out.read_valve_params(sim_config)
    options = Options(measurement_noise_m=args.noise_mm * 1e-3, pressure_noise_pa=args.pressure_noise_kpa * 1e3,
                      max_rel_error=args.max_error / 100.0, dynamic_budget_s=args.dynamic_seconds)

    def progress(text: str) -> None:
        say(f"[identify {time.monotonic() - started:6.1f} s] {text}")

    rec = read_recording(args.bag, namespace=args.namespace, measure=args.measure, pose_topic=args.pose_topic)
    progress(f"read {args.bag}: {len(rec.pressure.times_s)} pressures, {len(rec.setpoint.times_s)} set-points, "
             f"{len(rec.measured.times_s)} {'tip poses' if rec.measure == 'tip' else 'bellows lengths'}")
    evaluator = make_evaluator(args.workers, args.dask)
    progress(f"model evaluations on {evaluator.description}")
    try:
        with plain_warnings("identify"):
            result = identify(rec, start, start_valve, fits, evaluator, options, progress, quiet=args.quiet)
    finally:
        evaluator.close()

    date = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    provenance = f"identified from {Path(args.bag).resolve()} on {date} by bha identify"
    estimates = {e.name: e for stage in result.stages for e in stage.estimates}
    factors = {}
    sources = {}
    for f in fits:
        e = estimates[f.name]
        if f.stage == "valve" or e.factor is None or e.rel_std_error is None:  # not identifiable: kept
            continue
        for key in f.config_keys:
            factors[key] = e.factor
            sources[key] = f"{provenance} (+/- {100 * e.rel_std_error:.2g} %, 1 sigma)"
    entries = {k: (v, unit, sources[k]) for k, (v, unit) in config_out.scaled_entries(args.config, factors).items()}
    header = (f"Fitted by bha identify on {date} from the bag {Path(args.bag).resolve()}\n"
              f"starting from {Path(args.config).resolve()}; fitted: "
              + (", ".join(k for k in factors) or "nothing identifiable"))
    config_out.write_model_config(args.config, out, entries, header)
    sim_out = out.with_name(out.stem + "_simulator.yaml")
    config_out.write_simulator_params(sim_out, out, result.valve,
                                      f"Simulator on the arm fitted by bha identify on {date}\nvalve values: "
                                      + ("identified from " + str(Path(args.bag).resolve())
                                         if any(f.stage == "valve" for f in fits) else f"from {sim_config}"))
    plots = []
    if args.plot:
        from bha_ros.identify.plots import plot_fit
        from bha_ros.paths import make_output_dir

        progress("plotting predicted against measured")
        plots = plot_fit(rec, start, start_valve, result, make_output_dir(args.plot, "--plot"), options.slew_rate_pa_s)
    report = _report(args, fits, start, start_valve, result, options, out, sim_out, plots)
    if args.json:
        print(json.dumps(report))
    else:
        _print_report(report)
    return 0


def _installed_simulator_config() -> Path:
    from bha_ros.share import share_config

    return share_config("simulator.yaml")


def _start_values(f, start, start_valve):
    from bha_ros.identify.parameters import field_value

    if f.stage == "valve":
        return start_valve[0] if f.name == "valve_time_constant" else start_valve[1]
    values = [field_value(start, field) for field in f.fields]
    values = [list(v) if isinstance(v, tuple) else v for v in values]
    return values[0] if len(values) == 1 else values


def _scaled(value, factor):
    if isinstance(value, list):
        return [_scaled(v, factor) for v in value]
    return value * factor


def _report(args, fits, start, start_valve, result, options, out, sim_out, plots) -> dict:
    units = {"valve": ("kPa", options.pressure_noise_pa / 1e3), "static": ("mm", options.measurement_noise_m * 1e3),
             "dynamic": ("mm", options.measurement_noise_m * 1e3)}
    by_name = {f.name: f for f in fits}
    stages = []
    for stage in result.stages:
        unit, scale = units[stage.stage]
        params = []
        for e in stage.estimates:
            f = by_name[e.name]
            s0 = _start_values(f, start, start_valve)
            item = {"name": e.name, "unit": f.unit, "start": s0, "identifiable": e.identifiable}
            if e.identifiable:
                item.update(value=_scaled(s0, e.factor), factor=e.factor, rel_std_error=e.rel_std_error)
            else:
                item["reason"] = e.reason
            params.append(item)
        names = [e.name for e in stage.estimates if e.identifiable]
        correlated = [{"a": names[i], "b": names[j], "correlation": float(stage.correlation[i, j])}
                      for i in range(len(names)) for j in range(i + 1, len(names))
                      if abs(stage.correlation[i, j]) > 0.9]
        stages.append({"stage": stage.stage, "unit": unit, "rms_before": stage.rms_before * scale,
                       "rms_after": stage.rms_after * scale, "condition": stage.condition,
                       "evaluations": stage.evaluations, "parameters": params, "correlated": correlated})
    return {"bag": str(args.bag), "config": str(args.config), "out": str(out), "simulator_params": str(sim_out),
            "data": {"settled_holds": len(result.static_points), "unsettled_holds": result.unsettled_holds,
                     "dynamic_stretches": len(result.segments),
                     "dynamic_seconds": float(sum(s.times_s[-1] - s.times_s[0] for s in result.segments)),
                     "valve_samples": result.valve_samples, "dead_time_s": result.dead_time_s},
            "stages": stages, "plots": [str(p) for p in plots],
            "not_identifiable": [p["name"] for s in stages for p in s["parameters"] if not p["identifiable"]]}


def _value_text(value) -> str:
    if isinstance(value, list):
        return "[" + ", ".join(_value_text(v) for v in value) + "]"
    return f"{value:.5g}"


def _print_report(r: dict) -> None:
    d = r["data"]
    print(f"bha identify {r['bag']}: {d['settled_holds']} settled holds ({d['unsettled_holds']} not settled), "
          f"{d['dynamic_stretches']} dynamic stretches ({d['dynamic_seconds']:.1f} s), "
          f"{d['valve_samples']} valve samples, "
          f"dead time {1e3 * d['dead_time_s']:.0f} ms")
    for s in r["stages"]:
        print(f"  {s['stage']}: RMS error {s['rms_before']:.4g} -> {s['rms_after']:.4g} {s['unit']}, "
              f"condition {s['condition']:.3g}, {s['evaluations']} model evaluations")
        for p in s["parameters"]:
            if p["identifiable"]:
                print(f"    {p['name']:<20} {_value_text(p['value'])} {p['unit']}  (x{p['factor']:.4f} of "
                      f"{_value_text(p['start'])}, +/- {100 * p['rel_std_error']:.2g} %)")
            else:
                print(f"    {p['name']:<20} NOT IDENTIFIABLE: {p['reason']}; "
                      f"kept at {_value_text(p['start'])} {p['unit']}")
        for c in s["correlated"]:
            print(f"    correlated: {c['a']} and {c['b']} ({c['correlation']:+.3f})")
    plots = f"; plots: {', '.join(r['plots'])}" if r["plots"] else ""
    print(f"  wrote {r['out']} and {r['simulator_params']}{plots}")
