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
    """Import matplotlib's Figure, Agg canvas and ticker, without building the property
    lists of its Artist classes' help text.

    matplotlib gives every Artist subclass, as it is created, a ``set()`` whose signature
    and docstring list every property, and fills the ``%(Line2D:kwdoc)s``-style
    placeholders of its docstrings with such lists: ArtistInspector reads the docstring of
    each setter with regular expressions (~4500 of them), 0.97 G of the imports' 2.43 G
    instructions (measured: 0.83 G the ``set()`` help, 0.14 G the placeholders; a third of
    what every ``plot`` costs), for ``help()`` text that a figure written to a file never
    shows.  While these imports run, a class gets the plain ``set`` instead, which behaves
    the same (``Artist.set`` hands the keywords to the setters; neither the signature nor
    the docstring is read when drawing), and a placeholder a short note.  matplotlib's own
    functions are put back afterwards (and the notes dropped from its table of
    placeholders), for what is made later.  Nothing is changed if matplotlib is imported
    already or its functions are not where this expects them.
    """
    import sys
    if 'matplotlib.artist' in sys.modules:
        _import_figure_modules()
        return
    import matplotlib.artist as artist
    from matplotlib import _docstring
    own_set = artist.Artist.__dict__.get('_update_set_signature_and_docstring')
    own_kwdoc = getattr(artist, 'kwdoc', None)
    placeholders = getattr(getattr(_docstring, 'interpd', None), 'params', None)
    if not (isinstance(own_set, classmethod) and callable(own_kwdoc)
            and isinstance(placeholders, dict)):
        _import_figure_modules()
        return
    artist.Artist._update_set_signature_and_docstring = classmethod(_plain_set)
    artist.kwdoc = _no_kwdoc
    try:
        _import_figure_modules()
    finally:
        artist.Artist._update_set_signature_and_docstring = own_set
        artist.kwdoc = own_kwdoc
        for key in [k for k, v in placeholders.items() if v is _NO_KWDOC]:
            del placeholders[key]


def _plain_set(cls) -> None:
    """What matplotlib's ``_update_set_signature_and_docstring`` does that is not help
    text: mark ``cls.set`` as generated (the next subclass then gets its own too).
    """
    cls.set._autogenerated_signature = True


#: what a docstring's ``%(Name:kwdoc)s`` placeholder reads during :func:`import_drawing`
_NO_KWDOC = '(the properties: see help() of the class)'


def _no_kwdoc(_artist) -> str:
    return _NO_KWDOC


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
