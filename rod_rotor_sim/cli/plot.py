"""``rod-rotor-sim plot``: the standard condition-monitoring displays of a run.

FILE is a ``simulate`` output (.npz, compressed or not, or .csv) or an MCAP recording of the rig
(docs/ANALYSIS.md, "Standard displays").  Example::

    rod-rotor-sim plot run.npz --kind bode --station disk_1 --out plots --csv
    rod-rotor-sim plot runs/demo/demo.mcap --kind centerline --station bearing_a --units mil
"""
from __future__ import annotations

import argparse
import sys

from ..analysis.display_figures import KINDS, DisplayError, Options, render
from ..params.vocabulary import STATIONS
from ..recording.series import SeriesError, load_record


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('file', metavar='FILE', help='simulate output (.npz/.csv) or MCAP log')
    parser.add_argument('--kind', required=True, choices=KINDS, help='which display')
    parser.add_argument('--station', default='bearing_a', choices=STATIONS,
                        help='measurement station (default bearing_a)')
    parser.add_argument('--out', default='.', help='output folder (default: current folder)')
    parser.add_argument('--csv', action='store_true', help='also write the numbers as CSV')
    parser.add_argument('--units', choices=('um', 'mil'), default='um',
                        help='displacement unit (default um)')
    parser.add_argument('--amplitude', choices=('pp', '0-pk'), default='pp',
                        help='amplitude convention (default pk-pk)')
    parser.add_argument('--revs', type=int, default=None,
                        help='revolutions per spectrum window (cascade/waterfall 8, '
                             'full-spectrum 16) or shown in the orbit (2)')
    parser.add_argument('--rpm-bin', type=float, default=10.0,
                        help='Bode/polar speed bin [rpm]; 0 = every revolution')
    parser.add_argument('--filter-revs', type=int, default=2,
                        help='revolutions of the 1X/2X/0.5X tracking filter (default 2; >= 4 '
                             'is Hann-tapered and keeps oil whip out of 1X)')
    parser.add_argument('--namespace', default=None,
                        help='MCAP: the rotor namespace (default: the first found)')
    parser.add_argument('--slow-roll', default=None, metavar='LO:HI',
                        help='slow-roll compensation: subtract the 1X vector measured between LO '
                             'and HI rpm (shaft bow, runout) from every station first')


def run(args: argparse.Namespace) -> int:
    for flag, value in (('--revs', args.revs), ('--filter-revs', args.filter_revs)):
        if value is not None and value < 1:
            print(f'rod-rotor-sim plot: error: {flag} must be >= 1', file=sys.stderr)
            return 2
    from rod_rotor_sim._threads import DrawingPreload
    # the drawing's imports on a thread, overlapping the reading and the display's numbers
    # (a streamed record is read inside render, before its figure): render's figure code
    # joins the preload before its own matplotlib imports (_threads.drawing_ready)
    preload = DrawingPreload()
    opt = Options(unit=args.units, amp=args.amplitude, revs=args.revs, rpm_bin=args.rpm_bin,
                  filter_revs=args.filter_revs)
    try:
        rec = _record(args)
        if args.slow_roll is not None:
            rec = _slow_roll(rec, args.slow_roll, args.filter_revs)
        try:
            files = render(rec, args.kind, args.station, args.out, csv=args.csv, opt=opt)
        except SeriesError:
            # a file without an index streamed on the chance it has a waveform topic, and it
            # has none: the whole record (displacement topics) as before
            if not (hasattr(rec, 'segments') and rec.walked and not rec.waveform_found):
                raise
            rec = load_record(args.file, args.namespace)
            files = render(rec, args.kind, args.station, args.out, csv=args.csv, opt=opt)
    except (SeriesError, DisplayError) as exc:
        print(f'rod-rotor-sim plot: error: {exc}', file=sys.stderr)
        return 2
    finally:
        preload.close()             # no import left running, the collector as it was
    for f in files:
        print(f)
    return 0


#: an MCAP file larger than this gives the per-revolution displays (trend, Bode, polar)
#: segment by segment (memory: one segment) whatever it holds; so does a finished file with a
#: waveform topic (5 of its 16 fields read: 2x faster on the 48-s demo, the tables equal to
#: 2e-6 relative -- key pulses from the angle instead of the keyphasor topic) and a file
#: without an index (the tolerant walk: 5x less CPU than the whole record on an unfinished
#: demo; read whole after all if it has no waveform topic)
STREAM_BYTES = 200 << 20


def _record(args):
    """The displays' input.  An MCAP recording is read through its index for what the
    display shows: the per-revolution displays (trend, Bode, polar) of a long recording
    segment by segment, the displays of a window (orbit, spectra, centerline) from the
    chunks of that window; anything else, or a file without an index, is read whole.
    """
    from pathlib import Path
    from ..analysis.display_figures import MAX_ROWS, STREAMED_KINDS
    p = Path(args.file)
    if args.slow_roll is None and p.suffix == '.mcap' and p.is_file():
        if args.kind in STREAMED_KINDS and (p.stat().st_size > STREAM_BYTES
                                            or _streams(p)):
            from ..recording.series import StreamedRecord
            from ..recording.windows import check_namespace
            check_namespace(p, args.namespace)      # before a pass over the whole log
            return StreamedRecord(p, args.station, args.namespace)
        from ..recording.windows import display_record
        rec = display_record(p, args.kind, args.station, args.namespace, args.revs,
                             max_rows=MAX_ROWS)
        if rec is not None:
            return rec
    return load_record(args.file, args.namespace)


def _streams(p) -> bool:
    """True if ``p`` is a finished MCAP file (index intact) with a ``waveform`` topic, or
    an MCAP file without a usable index (whose topics only a walk would tell).
    """
    from ..recording import LogError, McapLog
    try:
        log = McapLog(p)
        return not log.indexed() or any(
            ch.topic.endswith('/waveform') for ch in log.channels.values())
    except LogError:
        return False


def _slow_roll(rec, text: str, filter_revs: int):
    """``rec`` slow-roll compensated in the rpm range ``LO:HI`` (DisplayError if bad)."""
    from ..analysis.displays import slow_roll_compensate
    try:
        lo, hi = (float(v) for v in text.split(':'))
        return slow_roll_compensate(rec, lo, hi, filter_revs)[0]
    except ValueError as exc:
        msg = str(exc) if 'rpm' in str(exc) else f'expected LO:HI in rpm, got {text!r}'
        raise DisplayError(f'--slow-roll: {msg}') from exc


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='rod-rotor-sim plot', description=__doc__)
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == '__main__':
    sys.exit(main())
