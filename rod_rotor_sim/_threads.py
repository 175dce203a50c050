"""One native (BLAS/OpenMP/numba) thread per process unless the user chose otherwise.

The project's linear algebra is small (a 12x12 solve, a least-squares fit of a few columns);
on this kind of 2-core machine an OpenBLAS thread pool spinning against the other node turned a
0.1 ms fit into 15 ms (measured).  Parallelism is across processes (sweep workers, nodes).
Importing this module (or calling :func:`limit_native_threads`) before numpy is first imported
applies it; a value the user set wins.
Bottom layer: imports nothing of the project.
"""
import os

NATIVE_THREAD_VARS = ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS',
                      'NUMBA_NUM_THREADS')


def limit_native_threads(env=None, n: int = 1) -> None:
    """Set every variable of :data:`NATIVE_THREAD_VARS` to ``n`` in ``env`` (default: this
    process's environment, inherited by its children) where it is not set already.
    """
    env = os.environ if env is None else env
    for var in NATIVE_THREAD_VARS:
        env.setdefault(var, str(n))


# Importing this module applies the limit, so an entry point can write
# ``import rod_rotor_sim._threads  # noqa: F401`` as its first import (before numpy's).
limit_native_threads()


class DrawingPreload:
    """matplotlib's Figure and Agg canvas (not pyplot) imported on a thread while the caller
    reads a log: ~0.4 CPU-s of imports that overlap the reading (pread, zstd, CRC and numpy's
    copies release the GIL).  The preload must be joined before the first matplotlib import
    of the caller's own: two threads importing one package at once can meet in its import
    cycle (``matplotlib.ticker`` <-> ``matplotlib.scale``), and Python's deadlock avoidance
    then hands one of them a partially initialised module (an ImportError seen in CI).
    :meth:`wait` joins this one; :func:`drawing_ready` joins every preload started, and the
    figure code calls it just before its own imports (so a reader that only computes when
    the figure asks for its data -- a streamed record -- still overlaps the imports).
    """

    _running: list = []             # started and not yet joined (any thread may join)

    def __init__(self):
        import threading
        self._thread = threading.Thread(target=self._work, name='plot-preload', daemon=True)
        DrawingPreload._running.append(self)
        self._thread.start()

    @staticmethod
    def _work() -> None:
        import gc
        # no cyclic collection during the imports: ~110 collections walking matplotlib's
        # new objects were 0.1 of their 0.45 s (measured); then the modules' objects are
        # frozen out of later collections (refcounting still frees what is dropped): left
        # in the young generation, the read's and the drawing's collections walked them all
        # again (0.2-0.4 s measured); close() hands them back
        was = gc.isenabled()
        gc.disable()
        try:
            import_drawing()
        except Exception:           # noqa: BLE001  the caller's own import reports it
            pass
        finally:
            gc.freeze()
            if was:
                gc.enable()

    def wait(self) -> None:
        """Block until the imports are done (at once if they are)."""
        self._thread.join()
        try:
            DrawingPreload._running.remove(self)
        except ValueError:          # joined already
            pass

    def close(self) -> None:
        """:meth:`wait`, then give the objects frozen after the imports back to the cyclic
        collector (a caller in a longer process -- tests, the scenario runner -- keeps
        collecting what was alive then).  Call when the drawing is done.
        """
        import gc
        self.wait()
        gc.unfreeze()


def import_drawing() -> None:
    """Import matplotlib's Figure, Agg canvas and ticker, without building the ``set()``
    help text of each of its Artist classes.

    matplotlib gives every Artist subclass, as it is created, a ``set()`` whose signature
    and docstring list every property: ArtistInspector reads the docstring of each setter
    with regular expressions (~4500 of them), 0.83 G of the imports' 2.43 G instructions
    (measured; a third of what every ``plot`` costs), for ``help()`` text that a figure
    written to a file never shows.  While these imports run, a class gets the plain
    ``set`` instead, which behaves the same (``Artist.set`` hands the keywords to the
    setters; neither the signature nor the docstring is read when drawing); matplotlib's
    own method is put back afterwards, for classes made later.  Nothing is changed if
    matplotlib is imported already or no longer has that method.
    """
    import sys
    if 'matplotlib.artist' not in sys.modules:
        import matplotlib.artist as artist
        own = artist.Artist.__dict__.get('_update_set_signature_and_docstring')
        if isinstance(own, classmethod):
            artist.Artist._update_set_signature_and_docstring = classmethod(_plain_set)
            try:
                _import_figure_modules()
            finally:
                artist.Artist._update_set_signature_and_docstring = own
            return
    _import_figure_modules()


def _plain_set(cls) -> None:
    """What matplotlib's ``_update_set_signature_and_docstring`` does that is not help
    text: mark ``cls.set`` as generated (the next subclass then gets its own too).
    """
    cls.set._autogenerated_signature = True


def _import_figure_modules() -> None:
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401
    import matplotlib.ticker  # noqa: F401


def drawing_ready() -> None:
    """Join every :class:`DrawingPreload` still running: call before importing matplotlib
    (at once when none was started or all are done).
    """
    for p in list(DrawingPreload._running):
        p.wait()
