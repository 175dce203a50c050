"""The paper's figure set and a claim-by-claim reproduction report.

Modules: :mod:`.jobs` (settings, continuation runs, worker pool), :mod:`.claims` (expectations,
labels, verdicts), :mod:`.sections` (what each section runs and builds), :mod:`.figures`,
:mod:`.report` (REPRODUCTION.md and :func:`reproduce`).

:func:`reproduce` writes a few PNGs and ``REPRODUCTION.md`` into ``out_dir``.  Every claim of
docs/MODEL.md section 5 is computed

* with the accurate ``fast`` bearing model (tabulated converged FDM) as dense continuation
  sweeps, for the config as shipped and every documented variant that applies
  (:data:`VARIANTS`: k44 = 2.0847e6, K11 = 3.0 / 4.3, sigma fixed, integral-rotor readings);
* with the paper's own oil-film solution (``paper`` model, ~30x slower) only at the paper's
  sample values (a continuation through those values alone), for the shipped config, k44 =
  2.0847e6 and the ``dynamic`` / ``gumbel`` pressure zones (which exist only in that model).

All runs of all sections are independent *jobs* (one exact serial continuation each), run on a
pool of ``workers`` processes; the result does not depend on the worker count.  Every job point
also records the mirror asymmetry ``max |O2 - O1|`` (clearances) at the Poincaré instants, so the
report shows whether the joint terms kb/kR can act at all (docs/MODEL.md section 7.2).

Sections (``only=`` selects some): ``bearing`` (Figs. 4-5, via
``rod_rotor_sim.analysis.bearing_figures.write_figures``), ``integrator`` (Figs. 6-7),
``integral`` (Fig. 8), ``speed`` (Figs. 9-17), ``stiffness`` (Figs. 18-26), ``eccentricity``
(Figs. 27-32), ``contact`` (Figs. 33-34 and the symmetry question).
"""
from .claims import ABBREV, Claim, count_clusters, crosscheck, route_summary, verdict  # noqa: F401
from .jobs import (SECTIONS, SIGMA1, STATIONS, VARIANTS, Job, Settings, run_job,  # noqa: F401
                   run_jobs)
from .report import reproduce, write_report  # noqa: F401
from .sections import BUILDS, DIRECT, PLANS  # noqa: F401
