"""The benchmark's markdown report and JSON record, from the measured configurations."""

from __future__ import annotations

import math
import statistics

import casadi as ca

from configs import FLAGS, IMPLS, TARGETS, TOLERANCE, Config


def _fmt_ratio(r: float | None) -> str:
    return "n/a" if r is None or not math.isfinite(r) else f"{r:.2f}x"


def median_ns(cfg: Config, impl: str) -> float | None:
    return statistics.median(cfg.ns[impl]) if cfg.ns.get(impl) else None


def paired_ratio(cfg: Config, num: str, den: str) -> float | None:
    """Median over the repetitions of num/den measured in the same repetition (back to back): robust
    against the machine's load changing between repetitions."""
    u, v = cfg.ns.get(num), cfg.ns.get(den)
    if not u or not v:
        return None
    return statistics.median(a / b for a, b in zip(u, v))


def report(cfgs: list[Config], sim: dict | None, meta: dict) -> tuple[str, dict]:
    out = []
    out.append(f"## syncgen step benchmark ({meta['date']})\n")
    out.append(f"{meta['machine']}; load average {meta['load_before']} before the run, {meta.get('load_after')} "
               f"after; {meta['cc_version']}; flags `{' '.join(FLAGS)}`; CasADi {ca.__version__}; "
               f"{meta['reps']} interleaved repetitions of ~{meta['ms']:g} ms per implementation "
               f"({'thread CPU time' if meta['clock'] == 'cpu' else 'wall time'}), medians; "
               f"instructions from callgrind over {meta['count_steps']} steps.\n")
    out.append("Times in ns per step (median over the repetitions); time ratios are the median of the ratios "
               "measured within each repetition (back to back); instructions per step (Ir) from callgrind. "
               "a = syncgen `sg_step` (public API, with its finite checks), a' = syncgen kernel only "
               "(`sg__law` + state copy), b = CasADi CodeGenerator `step` of the same design (+ state copy), "
               "b0 = CasADi CodeGenerator of the law designed with dense matrix products (`syncgen.synthesis.structure.dense()`, "
               "+ state copy), c = hand-written dense C.\n")
    head = ("| mode | real | n | a ns | a' ns | b ns | b0 ns | c ns | a/b | a'/b | a/b0 | a/c | a Ir | a' Ir | b Ir | "
            "b0 Ir | c Ir | a/b Ir | a'/b Ir | a/b0 Ir | check (max rel err) |")
    out.append(head)
    out.append("|" + "|".join(["---"] * (head.count("|") - 1)) + "|")
    ratios = {}
    for cfg in cfgs:
        if cfg.error and not cfg.ns:
            out.append(f"| {cfg.mode} | {cfg.real} | {cfg.n} | {cfg.error.splitlines()[0][:80]} |")
            continue
        ns = {i: median_ns(cfg, i) for i in IMPLS}
        ir = {i: cfg.ir.get(i) for i in IMPLS}

        def r(u, v):
            return u / v if u is not None and v else None

        def t(num, den):
            return paired_ratio(cfg, num, den)

        chk = cfg.check.get("max_rel_error", {})
        check_txt = (("ok " if cfg.check.get("passed") else "FAIL ")
                     + f"{max(chk[i] for i in IMPLS):.1e}" if chk else "n/a")
        fmt_ns = lambda v: "n/a" if v is None else f"{v:.1f}"          # noqa: E731
        fmt_ir = lambda v: "n/a" if v is None else f"{v:.0f}"          # noqa: E731
        out.append(f"| {cfg.mode} | {cfg.real} | {cfg.n} | {fmt_ns(ns['sg'])} | {fmt_ns(ns['sglaw'])} | "
                   f"{fmt_ns(ns['cas'])} | {fmt_ns(ns['casd'])} | {fmt_ns(ns['dense'])} | {_fmt_ratio(t('sg', 'cas'))} | "
                   f"{_fmt_ratio(t('sglaw', 'cas'))} | {_fmt_ratio(t('sg', 'casd'))} | {_fmt_ratio(t('sg', 'dense'))} | "
                   f"{fmt_ir(ir['sg'])} | {fmt_ir(ir['sglaw'])} | {fmt_ir(ir['cas'])} | {fmt_ir(ir['casd'])} | "
                   f"{fmt_ir(ir['dense'])} | {_fmt_ratio(r(ir['sg'], ir['cas']))} | "
                   f"{_fmt_ratio(r(ir['sglaw'], ir['cas']))} | {_fmt_ratio(r(ir['sg'], ir['casd']))} | {check_txt} |")
        ratios[cfg.key] = {"time": t("sg", "cas"), "time_kernel": t("sglaw", "cas"),
                           "ir": r(ir["sg"], ir["cas"]), "ir_kernel": r(ir["sglaw"], ir["cas"]),
                           "time_vs_casd": t("sg", "casd"), "time_kernel_vs_casd": t("sglaw", "casd"),
                           "ir_vs_casd": r(ir["sg"], ir["casd"]), "ir_kernel_vs_casd": r(ir["sglaw"], ir["casd"]),
                           "time_vs_dense": t("sg", "dense"), "ir_vs_dense": r(ir["sg"], ir["dense"])}
    out.append("")
    checked = [c for c in cfgs if c.check]
    if checked:
        sat = [c.check["saturated_fraction"] for c in checked]
        worst = {real: max((max(c.check["max_rel_error"][i] for i in IMPLS) for c in checked if c.real == real),
                           default=None) for real in ("double", "float")}
        out.append("Check before timing: 4 cases x 3 steps (fresh start, running, mixed started/enabled flags, "
                   f"saturation; {min(sat):.0%}-{max(sat):.0%} of the torques saturated) against d.step evaluated "
                   "by CasADi in double; error = max |difference| / max |reference| over tau and the next state; "
                   + "; ".join(f"{real}: worst {w:.1e} (tolerance {TOLERANCE[real]:g})" for real, w in worst.items()
                               if w is not None) + ".\n")
    spread = []
    for cfg in cfgs:
        for impl in IMPLS:
            v = cfg.ns.get(impl)
            if v and len(v) > 1:
                spread.append((max(v) - min(v)) / statistics.median(v))
    quart = []
    for cfg in cfgs:
        if cfg.ns.get("sg") and cfg.ns.get("cas") and len(cfg.ns["sg"]) >= 4:
            q1, _, q3 = statistics.quantiles([a / b for a, b in zip(cfg.ns["sg"], cfg.ns["cas"])], n=4)
            quart.append((q3 - q1) / paired_ratio(cfg, "sg", "cas"))
    if spread:
        out.append(f"Noise: spread (max-min)/median of the absolute times per cell: median {statistics.median(spread):.0%}, "
                   f"worst {max(spread):.0%}"
                   + (f"; interquartile range of the paired a/b ratios relative to their median: median "
                      f"{statistics.median(quart):.0%}, worst {max(quart):.0%}" if quart else "") + ".\n")

    if sim:
        out.append("### Validation simulation throughput\n")
        out.append("C run and numpy run alternate; C / numpy is the median of the per-pair ratios; the C wall "
                   "time is the whole process (start, CSV output of every recorded row, JSON summary).\n")
        out.append("| simulation | steps | wall (median) | steps/s | ns/step | numpy loop steps/s | numpy us/step | "
                   "C / numpy (wall) | C / numpy (CPU time) | trajectory check |")
        out.append("|---|---|---|---|---|---|---|---|---|---|")
        out.append(f"| `{sim['spec']}` compiled `_sim` vs numpy_loop.py | {sim['steps']} | {sim['wall_s'] * 1e3:.1f} ms "
                   f"| {sim['steps_per_s']:.3g} | {sim['ns_per_step']:.0f} | {sim['numpy_steps_per_s']:.3g} | "
                   f"{sim['numpy_us_per_step']:.1f} | {sim['ratio']:.0f}x | "
                   f"{'n/a' if sim['cpu_ratio'] is None else format(sim['cpu_ratio'], '.0f') + 'x'} | "
                   f"{'ok' if sim['trajectory_ok'] else 'MISMATCH'}: max abs q diff "
                   f"{sim['trajectory_max_abs_diff']:.1e} rad over {sim['trajectory_rows_compared']} rows |")
        out.append("")
        out.append("Where the time goes: variants of the same generated `_sim.c`, each with one more part taken out "
                   "(benchmarks/sim_throughput.py; bounds, not the target's figure), run in the same pairs:\n")
        out.append("| variant | ns/step | C / numpy (wall) |")
        out.append("|---|---|---|")
        out.append(f"| as built | {sim['ns_per_step']:.0f} | {sim['ratio']:.0f}x |")
        for v in sim["variants"]:
            out.append(f"| {v['variant']} | {v['ns_per_step']:.0f} | {v['ratio']:.0f}x |")
        out.append("")

    out.append("### Targets (issue 7)\n")
    verdicts = {}

    def target_rows(n, limit, label, suffix, against):
        rows = [(k, v) for k, v in ratios.items() if k.split("_")[-2] == str(n)]
        if not rows:
            out.append(f"- {label} {against}: not measured in this run")
            return
        for k, v in rows:
            tm = v["time" + suffix]
            ok = tm is not None and tm <= limit
            verdicts[f"{label} {against}:{k}"] = ok
            close = tm is not None and abs(tm - limit) <= 0.02 * limit
            f3 = lambda x: "n/a" if x is None else f"{x:.3f}x"          # noqa: E731
            out.append(f"- {label} {against}, {k.replace('_', ' ')}: time {f3(tm)} "
                       f"(kernel only {f3(v['time_kernel' + suffix])}), instructions {f3(v['ir' + suffix])} "
                       f"(kernel only {f3(v['ir_kernel' + suffix])}) -> {'reached' if ok else 'NOT reached'}"
                       + (" (within 2% of the target: inside the measurement noise)" if close else ""))

    for suffix, against in (("", "(b: CasADi CodeGenerator of the same design d.step)"),
                            ("_vs_casd", "(b0: CasADi CodeGenerator of the law with dense matrix products)")):
        target_rows(4, TARGETS["n4"], f"generated / CasADi at n=4 (target <= {TARGETS['n4']:g}x)", suffix, against)
        target_rows(64, TARGETS["n64"], f"generated / CasADi at n=64 Hadamard (target <= {TARGETS['n64']:g}x)",
                    suffix, against)
    if sim:
        ok = sim["ratio"] >= TARGETS["sim"]
        verdicts["sim"] = ok
        out.append(f"- simulation / numpy (target >= {TARGETS['sim']:g}x): {sim['ratio']:.0f}x -> "
                   f"{'reached' if ok else 'NOT reached'}")
    out.append("")
    results = {"meta": meta, "configs": [
        {"mode": c.mode, "n": c.n, "real": c.real, "ns_per_step_reps": c.ns, "ns_per_step_median":
         {i: median_ns(c, i) for i in IMPLS if c.ns.get(i)}, "instructions_per_step": c.ir, "check": c.check,
         "error": c.error} for c in cfgs], "ratios": ratios, "simulation": sim, "verdicts": verdicts}
    return "\n".join(out), results
