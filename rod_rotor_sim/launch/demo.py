"""The main job: simulator + analyzer + recorder on the paper's rotor, a scripted session, and a
summary read back from the MCAP log.

``rod-rotor-sim demo --out runs/demo`` (what ``make run`` calls):

1. starts ``recorder``, ``analyzer`` and ``simulator`` (``bearing.model:=fast``, the table model
   that runs well above real time) as separate processes in namespace ``/rotor``, in an isolated
   ROS 2 environment of its own (a free ``ROS_DOMAIN_ID`` it locks, localhost-only discovery,
   ``ROS_HOME`` under the output folder), so it never sees or disturbs other ROS processes.  In
   that order: each starts once the recorder listens to what the ones before publish, so the
   file holds every analyzer result from the first block on;
2. runs a scripted session through parameter service calls.  Every hold is measured in
   *simulation* time (the ``speed`` topic's stamps), so a slow machine gives the same number of
   revolutions per plateau, only later.  Default (shipped config, k44 = 2.0847e7, ``fast``):

   - ω̄ = 1.0 (2141.8 rpm), 10 s: stable synchronous (period-1) unbalance response;
   - ramp at 300 rpm/s through the film's stability threshold (between ω̄ ≈ 1.3 and 1.5 for
     this rotor) to ω̄ = 1.6 (3427 rpm), 18 s there: the half-frequency oil whip grows out of the
     1X orbit within ~150 revolutions and locks in period-2 (dominant order 0.5);
   - on that plateau the joint's bending stiffness ``contact.kb`` is halved, 14 s more.

   Measured offline for this schedule (``rod_rotor_sim.rotor.Simulation`` + the classifier):
   period-1 up to ω̄ = 1.4 from a settled orbit, whirl at 1.5 (slow growth, ~650 rev) and 1.6
   (~150 rev), contact with the bearing wall by ω̄ ≈ 1.7.
3. stops every node with SIGINT (recorder last, so it finishes the file);
4. reads ``<out>/demo.mcap`` back and prints, from the file only: messages per topic and
   achieved rates, sample completeness (publish grid, keyphasor revolution numbers, waveform
   blocks), the simulator's achieved real-time factor, the parameter changes seen, per plateau
   the motion class the analyzer reported *after the plateau settled* and the 1X / 0.5X
   amplitudes, the time the sub-synchronous component overtook 1X, and the plots it wrote.

Why settle: from the gravity equilibrium (and after every speed change) the unbalance response
needs ~90 revolutions to build up, and the analyzer's class covers its last 64 Poincaré points;
reports inside that transient say "quasi-periodic"/"chaotic" at speeds where the settled motion
is period-1.  Only reports from the second half of a plateau, and at least ``SETTLE_REVS`` after
its start, count.
"""
from __future__ import annotations

import math
import sys
import time
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path

from rod_rotor_sim import recording
from rod_rotor_sim.launch.rig import (ANALYZER_NODE, NAMESPACE, SESSION_STATUS, SIM_NODE,
                                      WBAR1_RPM, Rig)
from rod_rotor_sim.recording import inspect
# wbar 1.0 (period-1) and wbar 1.6 (oil whip, period-2 at 0.5X), see the module docstring
DEFAULT_SPEEDS = (2141.8, 3427.0)
DEFAULT_BEARING = 'fast'
# hold weights of the phases (first plateau, each later plateau, the stiffness change)
W_FIRST, W_PLATEAU, W_KB = 10.0, 18.0, 14.0
SETTLE_REVS = 160             # transient (~90 rev) + most of the analyzer's 64-point window


def schedule(speeds, duration, kb_factor):
    """[(kind, value, hold_s)]: the first plateau, later plateaus, the stiffness change."""
    phases = [('speed_rpm', speeds[0], W_FIRST)]
    phases += [('speed_rpm', s, W_PLATEAU) for s in speeds[1:]]
    if kb_factor != 1.0:
        phases.append(('contact.kb', kb_factor, W_KB))
    total = sum(w for _, _, w in phases)
    return [(k, v, duration * w / total) for k, v, w in phases]


def run_demo(args) -> int:
    """Run the demo session with the options of ``rod-rotor-sim demo``
    (:mod:`rod_rotor_sim.cli.demo`).
    """
    wall0 = time.monotonic()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / 'logs').mkdir(exist_ok=True)
    mcap_path = out / 'demo.mcap'
    if mcap_path.exists():
        mcap_path.unlink()
    try:
        speeds = [float(s) for s in str(args.speeds).split(',') if s.strip()]
    except ValueError:
        speeds = []
    if not speeds or args.duration <= 0:
        print('demo: error: --speeds must list at least one speed [rpm], --duration > 0',
              file=sys.stderr)
        return 2
    rig = Rig(out, mcap_path, config=args.config, bearing=args.bearing,
              sim_params=[f'speed_rpm:={speeds[0]}'] + list(args.sim_arg),
              startup_timeout=args.startup_timeout)
    phases = schedule(speeds, args.duration, args.kb_factor)
    print(f'demo: starting recorder, analyzer, simulator (bearing.model={args.bearing}) in a '
          f'private ROS domain (localhost only), logs in {out / "logs"}; the first start '
          f'compiles the numba kernels', flush=True)

    def body(session):
        plan = ', '.join(f'{v:g} rpm for {h:.0f} s' if k == 'speed_rpm' else
                         f'contact.kb x{v:g} for {h:.0f} s' for k, v, h in phases)
        print(f'demo: rig up after {time.monotonic() - wall0:.0f} s; session (simulation '
              f'time): {plan}; ramps at {args.ramp:g} rpm/s', flush=True)
        settings = {k: session.get(k) for k in ('bearing.model', 'integration.integrator',
                                                'integration.steps_per_rev', 'contact.kb',
                                                'contact.kr', 'publish_rate_hz',
                                                'real_time_factor')}
        session.set(speed_ramp_rpm_per_s=float(args.ramp))
        session.publish_status(dict(settings, plan=plan), 'session started')
        t_sim0 = session.sim_t
        for kind, value, hold in phases:
            stamp = f'demo: sim {session.sim_t - t_sim0:6.1f} s'
            if kind == 'speed_rpm':
                session.set(speed_rpm=float(value))
                print(f'{stamp}  speed_rpm -> {value:g} (wbar {value / WBAR1_RPM:.3f})',
                      flush=True)
                tol = max(1.0, 1e-4 * value)
                session.wait(lambda: session.rpm is not None and abs(session.rpm - value) <= tol,
                             5.0 * abs(value - (session.rpm or value)) / max(args.ramp, 1.0)
                             + 60.0, f'the speed to reach {value:g} rpm')
            else:
                kb0 = float(session.get('contact.kb'))
                session.set(contact__kb=float(kb0 * value))
                print(f'{stamp}  contact.kb -> {kb0 * value:.4g} N/m (x{value:g})', flush=True)
            session.hold(hold, f'{hold:.0f} s of simulation after {kind}')
        session.publish_status(dict(settings, plan=plan), 'session done')
        session.spin_for(0.3)
        print(f'demo: session done (sim {session.sim_t - t_sim0:.1f} s); stopping the nodes',
              flush=True)

    code, _ = rig.run(body)
    if not mcap_path.exists():
        return 1
    ok = print_summary(mcap_path, None if args.no_plots else out / 'plots',
                       bearing=args.bearing)
    print(f'demo: total wall time {time.monotonic() - wall0:.0f} s')
    return code or (0 if ok else 1)


# --------------------------------------------------------------------------------------------
# summary from the file

def _stamp(h):
    return h.stamp.sec + h.stamp.nanosec * 1e-9


@dataclass
class Recorded:
    """What the summary needs, from one decoding pass over the log."""

    speed: list = field(default_factory=list)          # (sim_s, rpm, log_ns)
    motion: list = field(default_factory=list)         # (sim_s, station, motion, order)
    orders: dict = field(default_factory=lambda: defaultdict(list))   # station: (sim_s, {n: a})
    pacing: dict = field(default_factory=dict)         # last simulator pacing values
    contact: dict = field(default_factory=dict)        # last simulator contact values
    grid: dict = field(default_factory=lambda: defaultdict(list))     # topic: stamps [ns]
    revs: list = field(default_factory=list)           # keyphasor revolution numbers
    wave: list = field(default_factory=list)           # (first stamp, width, last t) per block
    declared: dict = field(default_factory=dict)       # (node, name): value, from 'new' events
    session: dict = field(default_factory=dict)        # the demo's own session status
    analyzer_input: dict = field(default_factory=dict)  # last analyzer input status


def read_back(path) -> Recorded:
    import numpy as np
    r = Recorded()

    def wanted(topic, ty):
        return topic == '/diagnostics' or topic == '/parameter_events' \
            or topic == f'{NAMESPACE}/speed' or topic == f'{NAMESPACE}/keyphasor' \
            or topic == f'{NAMESPACE}/waveform' \
            or (topic.startswith(f'{NAMESPACE}/') and topic.endswith('/displacement')) \
            or (topic.startswith(f'{NAMESPACE}/analysis/') and topic.endswith('/orders'))

    for ch, schema, msg, m in inspect.decoded_messages(path, wanted):
        topic = ch.topic
        if topic == f'{NAMESPACE}/speed':
            if m.velocity:
                r.speed.append((_stamp(m.header), m.velocity[0] * 30.0 / math.pi, msg.log_time))
        elif topic.endswith('/displacement'):
            r.grid[topic].append(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)
        elif topic == f'{NAMESPACE}/keyphasor':
            try:
                r.revs.append(int(m.source))
            except ValueError:
                pass
        elif topic == f'{NAMESPACE}/waveform':
            n = m.width * m.height
            data = np.frombuffer(bytes(m.data), '<f8').reshape(n, -1) if n else None
            if data is not None:
                r.wave.append((float(data[0, 0]), n, float(data[-1, 0])))
        elif topic.endswith('/orders'):
            station = topic.split('/')[-2]
            r.orders[station].append((_stamp(m.header), dict(zip(m.name, m.position))))
        elif topic == '/diagnostics':
            for st in m.status:
                values = {kv.key: kv.value for kv in st.values}
                name = st.name.rsplit(':', 1)[-1].strip()
                if name.endswith(' motion'):
                    order = values.get('dominant_order') or ''
                    r.motion.append((_stamp(m.header), name[: -len(' motion')],
                                     values.get('motion', st.message),
                                     float(order) if order else None))
                elif st.name == f'{ANALYZER_NODE}: input':
                    r.analyzer_input = values
                elif st.name == SESSION_STATUS:
                    r.session = values
                elif st.name.startswith(f'{SIM_NODE}:') and name == 'pacing':
                    r.pacing = values
                elif st.name.startswith(f'{SIM_NODE}:') and name == 'contact':
                    r.contact = values
        elif topic == '/parameter_events':
            for p in m.new_parameters:
                r.declared[(m.node, p.name)] = inspect.parameter_value(p.value)
    return r


@dataclass
class Plateau:
    t0: float
    t1: float
    rpm: float
    label: str


def split_plateaus(rec: Recorded, changes, phases=()) -> list[Plateau]:
    """Constant-speed intervals (sim time) of the speed topic, split at recorded changes of the
    simulator's contact stiffness (log time mapped to sim time through the speed samples) and at
    ``phases``, a scenario's ``(sim_s, label)`` phase changes.
    """
    import bisect
    if not rec.speed:
        return []
    t = [s[0] for s in rec.speed]
    rpm = [s[1] for s in rec.speed]
    logs = [s[2] for s in rec.speed]
    cuts = list(phases)                 # (sim_s, label) of a scenario's phase changes
    phase_t = [tc for tc, _ in phases]
    for c in changes:
        if c.node == SIM_NODE and c.name in ('contact.kb', 'contact.kr'):
            i = min(bisect.bisect_left(logs, c.log_ns), len(t) - 1)
            if any(0.0 <= t[i] - tp < 1.0 for tp in phase_t):
                continue            # the change a scenario phase made: that phase's cut
            cuts.append((t[i], f'{c.name} {inspect.format_value(c.value)}'))
    out = []
    for a, b, mean_rpm in inspect.plateaus(t, rpm, tol_rpm=max(1.0, 1e-4 * max(rpm)),
                                           min_len_s=0.5):
        edges = [a] + [tc for tc, _ in cuts if a < tc < b] + [b]
        for k, (x0, x1) in enumerate(zip(edges, edges[1:])):
            before = [(tc, lbl) for tc, lbl in cuts if tc <= x0]
            if phases:              # a scenario: the phase label (and a later kb change)
                label = max(before)[1] if before else 'before the first phase'
            else:
                label = ', '.join(lbl for _, lbl in before) or 'initial contact stiffness'
            if phases and not before:
                continue            # the rig settling before the scenario's first phase
            out.append(Plateau(x0, x1, mean_rpm, label))
    return out


def plateau_report(p: Plateau, rec: Recorded):
    """Settled analyzer classes of one plateau: (settle_from_s, {station: Counter}, orders)."""
    f = p.rpm / 60.0
    # at rest (0 rpm) there are no revolutions to wait for: the second half of the plateau
    settle = p.t0 + max(0.5 * (p.t1 - p.t0), SETTLE_REVS / f if f > 0.0 else 0.0)
    per = defaultdict(Counter)
    dom = defaultdict(list)
    for ts, station, motion, order in rec.motion:
        if settle <= ts <= p.t1 + 1e-6:
            per[station][motion] += 1
            if order is not None:
                dom[station].append(order)
    last = {}
    for station, series in rec.orders.items():
        inside = [v for ts, v in series if settle <= ts <= p.t1 + 1e-6]
        if inside:
            last[station] = inside[-1]
    return settle, per, dom, last


def whirl_onset(rec: Recorded, station='bearing_a'):
    """First analyzer order fit where the 0.5X amplitude exceeds 1X (radial, x and y)."""
    for ts, v in rec.orders.get(station, []):
        half = math.hypot(v.get('x_0.5X', 0.0), v.get('y_0.5X', 0.0))
        one = math.hypot(v.get('x_1X', 0.0), v.get('y_1X', 0.0))
        if half > one:
            return ts, half, one
    return None


def _rpm_at(rec, ts):
    best = min(rec.speed, key=lambda s: abs(s[0] - ts)) if rec.speed else (ts, float('nan'), 0)
    return best[1]


def print_summary(path, plot_dir, bearing=None, phases=()) -> bool:
    """Print the summary from the file; True if the file is finished and every plateau got a
    settled class.
    """
    s = inspect.summarize(path)
    rec = read_back(path)
    changes = inspect.parameter_changes(path)
    intact = s.complete and not s.problems
    print()
    print(f'=== summary read back from {path} ===')
    state = 'finished, intact' if intact else f'DAMAGED: {"; ".join(map(str, s.problems))}'
    print(f'file: {s.size / 1e6:.2f} MB, {state} (profile {s.profile or "?"}, rosbag2 metadata '
          f'{"yes" if s.has_rosbag2_metadata else "no"}); {s.messages} messages on '
          f'{len(s.topics)} topics over {s.duration_s:.1f} s')
    model = rec.session.get('bearing.model') or rec.declared.get((SIM_NODE, 'bearing.model'))
    if model is None:
        model = f'{bearing or "?"} (as started; not in the log)'
    extra = ''
    if rec.session:
        extra = (f', {rec.session.get("integration.integrator", "?")} '
                 f'{rec.session.get("integration.steps_per_rev", "?")} steps/rev, publishing at '
                 f'{rec.session.get("publish_rate_hz", "?")} Hz')
    pace = rec.pacing
    if pace:
        print(f'simulator: bearing.model = {model}{extra}; achieved real-time factor '
              f'{float(pace.get("achieved_rtf", "nan")):.2f} of '
              f'{float(pace.get("requested_rtf", "nan")):g} '
              f'requested, {pace.get("slips", "?")} slips, '
              f'{float(pace.get("revolutions", "nan")):.0f} revolutions, sim time '
              f'{float(pace.get("sim_time_s", "nan")):.1f} s')
    else:
        print(f'simulator: bearing.model = {model}{extra}; no pacing status in the log')
    if rec.contact:
        print(f'bearing-wall contact: {rec.contact.get("events", "?")} events '
              f'(in contact at the end: {rec.contact.get("in_contact", "?")})')
    print(f'  {"topic":34s} {"type":36s} {"messages":>9s} {"rate Hz":>9s}')
    for t in sorted(s.topics.values(), key=lambda x: x.topic):
        print(f'  {t.topic:34s} {t.type_name:36s} {t.count:9d} {t.rate_hz:9.1f}')

    # completeness: the sample grid, revolution numbers and waveform blocks have no holes
    print('completeness (from the first recorded sample on):')
    for topic, st in sorted(rec.grid.items()):
        st = sorted(st)
        steps = sorted(b - a for a, b in zip(st, st[1:]))
        step = steps[len(steps) // 2] if steps else 0
        missing = sum(round((b - a) / step) - 1 for a, b in zip(st, st[1:])
                      if step and b - a > 1.5 * step)
        print(f'  {topic}: {len(st)} samples, grid {1e9 / step if step else 0:.0f} Hz, '
              f'{missing} missing')
    if rec.revs:
        gaps = sum(1 for a, b in zip(rec.revs, rec.revs[1:]) if b != a + 1)
        print(f'  {NAMESPACE}/keyphasor: revolutions {rec.revs[0]}..{rec.revs[-1]}, '
              f'{gaps} gaps')
    if rec.wave:
        gaps = 0
        for (a0, n0, e0), (a1, n1, e1) in zip(rec.wave, rec.wave[1:]):
            dt = (e1 - a1) / max(n1 - 1, 1)
            gaps += a1 - e0 > 1.5 * dt
        print(f'  {NAMESPACE}/waveform: {len(rec.wave)} blocks, '
              f'{sum(n for _, n, _ in rec.wave)} samples, {gaps} gaps between blocks')

    a = rec.analyzer_input
    if a:
        # the analyzer listens before the simulator starts, the recorder subscribes once it
        # sees the topic: the first blocks may be analysed (their results are in the file) but
        # not recorded; the keyphasor's revolution numbers say where the file starts
        first = f', the file from revolution {rec.revs[0]} on' if rec.revs else ''
        print(f'  analyzer input: {a.get("blocks", "?")} waveform blocks analysed '
              f'({len(rec.wave)} recorded{first}), {a.get("gaps", 0)} gaps (blocks it missed), '
              f'{a.get("late_blocks", 0)} late, {a.get("restarts", 0)} window restarts '
              f'({a.get("restart: speed change", 0)} for speed changes), compute '
              f'{float(a.get("compute_s_total", "nan")):.1f} s')
    print(f'parameter changes seen ({len(changes)}):')
    for c in changes:
        print(f'  +{(c.log_ns - s.start_ns) / 1e9:7.2f} s  {c.node}  {c.name} = '
              f'{inspect.format_value(c.value)}')

    plats = split_plateaus(rec, changes, phases)
    print(f'plateaus (sim time; motion = analyzer /diagnostics reports after the plateau '
          f'settled: second half, >= {SETTLE_REVS} rev in):')
    all_classed = bool(plats)
    prev = None
    for i, p in enumerate(plats, 1):
        f = p.rpm / 60.0
        settle, per, dom, last = plateau_report(p, rec)
        if prev is not None and abs(prev[0].rpm - p.rpm) > 1.0:
            q = prev[0]
            print(f'  --> ramp {q.rpm:.1f} -> {p.rpm:.1f} rpm, sim {q.t1:.1f}-{p.t0:.1f} s '
                  f'(every analyzer window restarts while the speed moves: no class)')
        print(f'  [{i}] {p.rpm:.1f} rpm (wbar {p.rpm / WBAR1_RPM:.3f}), {p.label}: sim '
              f'{p.t0:.1f}-{p.t1:.1f} s, {(p.t1 - p.t0) * f:.0f} rev')
        if not per:
            all_classed = False
            print(f'      motion: no settled report (settles from {settle:.1f} s)')
        else:
            n_rep = max(sum(c.values()) for c in per.values())
            cls = {st: c.most_common(1)[0] for st, c in per.items()}
            orders = {st: sorted(v)[len(v) // 2] for st, v in dom.items() if v}
            names = {m for m, _ in cls.values()}
            if len(names) == 1 and all(n == sum(per[st].values()) for st, (_, n) in cls.items()):
                o = sorted(orders.values())
                o_txt = f', dominant order {o[len(o) // 2]:.2f}' if o else ''
                print(f'      motion: {names.pop()} at all {len(cls)} stations{o_txt} '
                      f'({n_rep} settled reports each)')
            else:
                txt = '; '.join(
                    f'{st} {m} {n}/{sum(per[st].values())}'
                    + (f' ({orders[st]:.2f}X)' if st in orders else '')
                    for st, (m, n) in sorted(cls.items()))
                print(f'      motion: {txt}')
        for st in ('bearing_a', 'disk_1'):
            v = last.get(st)
            if v:
                one = math.hypot(v.get('x_1X', 0.0), v.get('y_1X', 0.0)) * 1e6
                half = math.hypot(v.get('x_0.5X', 0.0), v.get('y_0.5X', 0.0)) * 1e6
                rel = ''
                pv = prev[3].get(st) if prev is not None and abs(prev[0].rpm - p.rpm) <= 1.0 \
                    else None
                if pv:
                    one0 = math.hypot(pv.get('x_1X', 0.0), pv.get('y_1X', 0.0)) * 1e6
                    half0 = math.hypot(pv.get('x_0.5X', 0.0), pv.get('y_0.5X', 0.0)) * 1e6
                    # a relative change of a component below 0.5 um is noise, not a change
                    rel = (f'; vs [{i - 1}]: 1X {100 * (one / one0 - 1) if one0 else 0:+.2f} %'
                           + (f', 0.5X {100 * (half / half0 - 1):+.2f} %' if half0 > 0.5
                              else ''))
                print(f'      {st}: 1X {one:.1f} um, 0.5X {half:.1f} um (0-peak, radial){rel}')
        prev = (p, settle, per, last)
    onset = whirl_onset(rec)
    if onset:
        ts, half, one = onset
        rpm = _rpm_at(rec, ts)
        arrived = [p for p in plats if p.t0 <= ts and abs(p.rpm - rpm) <= 1.0]
        after = (f', {(ts - arrived[0].t0) * rpm / 60:.0f} rev after reaching that speed'
                 if arrived else '')
        print(f'sub-synchronous whirl: bearing_a 0.5X ({half * 1e6:.1f} um) first exceeded 1X '
              f'({one * 1e6:.1f} um) at sim {ts:.1f} s, {rpm:.0f} rpm (wbar '
              f'{rpm / WBAR1_RPM:.2f}){after}')
    else:
        print('sub-synchronous whirl: 0.5X never exceeded 1X at bearing_a')
    paths = []
    if plot_dir is not None:
        try:
            paths = inspect.plot_log(path, plot_dir)
        except recording.LogError as exc:
            print(f'plots: not written ({exc})')
        print('plots:')
        for p in paths:
            print(f'  {p}')
    print(f'recording: {path}   (inspect: rod-rotor-sim mcap info {path}; '
          f'replay: replay {path})')
    return intact and all_classed
