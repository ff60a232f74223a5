"""The viewer's render queue: one render at a time, a bounded wait, superseded work dropped.

Renders run one after another on one worker thread (the renderer's
parallel kernels must not run from two threads at once, and one thread
keeps the renders' temporary arrays in one allocator arena, so the
server's memory does not grow with the number of request threads that
once rendered). Request threads hand a job to :meth:`RenderQueue.submit`
and wait for its answer. The queue's rules:

* **Coalescing.** A job whose key equals one already waiting or running
  (the same image: same side, light, camera, optics, quality, exposure)
  is not queued again; its request waits for that job's answer.
* **Superseding.** A job carries its client's token and a sequence number
  (the page's ``client`` and ``seq``). A newer job of the same client and
  side removes that client's older waiting jobs of that side (they answer
  :class:`Superseded`, HTTP 409), and cancels its running *fine* job: the
  render checks :meth:`Job.check` between its bands of rows and stops.
  Jobs another request waits on (coalesced) are left alone.
* **Order.** Waiting drafts (a pointer being dragged) run before waiting
  fine images, each kind oldest first.
* **Bound.** At most ``max_waiting`` jobs wait (the running one apart);
  one more is refused at once with :class:`QueueFull` (HTTP 503 with
  ``Retry-After``), so no request waits behind an unbounded queue.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field
from typing import Any

from ..errors import ConfigError

#: Renders allowed to wait for the worker (the running one apart); one more is answered 503.
MAX_WAITING = 8
#: Seconds a refused client is asked to wait before it tries again (``Retry-After``).
RETRY_AFTER_S = 1


class QueueFull(Exception):
    """The render queue holds :data:`MAX_WAITING` jobs already (HTTP 503, ``Retry-After``)."""

    status = 503


class Superseded(Exception):
    """A newer request of the same client replaced this one before it was rendered (HTTP 409)."""

    status = 409


@dataclass(eq=False)
class Job:
    """One render handed to the queue.

    Parameters
    ----------
    key : hashable
        What the job renders; equal keys are one job.
    run : callable(Job) -> object
        The render; it calls :meth:`check` between its steps.
    client : str or None
        The requesting page's token (None: never superseded).
    side : str
        The image it renders (superseding is per client and side).
    quality : str
        ``"draft"`` or ``"fine"``; only a running fine job is cancelled.
    seq : float
        The page's sequence number; larger is newer.
    """

    key: Hashable
    run: Callable[[Job], Any]
    client: str | None = None
    side: str = ""
    quality: str = "draft"
    seq: float = 0.0
    result: Any = None
    error: BaseException | None = None
    cancelled: bool = False
    waiters: int = 1
    done: threading.Event = field(default_factory=threading.Event, repr=False)

    def check(self) -> None:
        """Raise :class:`Superseded` if a newer request of this job's client cancelled it."""
        if self.cancelled:
            raise Superseded(f"superseded by a newer request of client {self.client!r}")


class RenderQueue:
    """Runs submitted renders one at a time on its own worker thread (see the module).

    Parameters
    ----------
    max_waiting : int
        Jobs allowed to wait (at least 1); more are refused with :class:`QueueFull`.
    """

    def __init__(self, max_waiting: int = MAX_WAITING) -> None:
        if not (isinstance(max_waiting, int) and max_waiting >= 1):
            raise ConfigError(f"max_waiting must be a positive integer, got {max_waiting!r}")
        self.max_waiting = max_waiting
        self._cond = threading.Condition()
        self._waiting: deque[Job] = deque()
        self._running: Job | None = None
        self._worker: threading.Thread | None = None
        self._closed = False
        self.counts = {"rendered": 0, "coalesced": 0, "superseded": 0, "cancelled": 0, "refused": 0}

    @property
    def waiting(self) -> int:
        """Jobs waiting now (the running one apart)."""
        with self._cond:
            return len(self._waiting)

    def submit(self, job: Job) -> Any:
        """Queue ``job`` (or join an equal one) and wait for its result.

        Parameters
        ----------
        job : Job
            The render.

        Returns
        -------
        object
            What ``job.run`` returned (for a coalesced job, what the equal job returned).

        Raises
        ------
        QueueFull
            If :attr:`max_waiting` jobs wait already.
        Superseded
            If a newer request of the same client replaced or cancelled it.
        Exception
            Whatever ``job.run`` raised.
        """
        with self._cond:
            if self._closed:
                raise QueueFull("the viewer is stopping")
            same = next((j for j in (self._running, *self._waiting)
                         if j is not None and j.key == job.key and not j.cancelled), None)
            if same is not None:
                same.waiters += 1
                self.counts["coalesced"] += 1
                job = same
            else:
                self._supersede(job)
                if len(self._waiting) >= self.max_waiting:
                    self.counts["refused"] += 1
                    raise QueueFull(f"{len(self._waiting)} renders wait already (bound {self.max_waiting})")
                self._waiting.append(job)
                if self._worker is None:
                    self._worker = threading.Thread(target=self._work, name="passive3d-render", daemon=True)
                    self._worker.start()
                self._cond.notify_all()
        job.done.wait()
        if job.error is not None:
            raise job.error
        return job.result

    def _supersede(self, job: Job) -> None:
        """Drop the older waiting jobs of ``job``'s client and side; cancel its running fine job."""
        if job.client is None:
            return

        def older(j: Job) -> bool:
            return j.client == job.client and j.side == job.side and j.seq < job.seq and j.waiters == 1

        for j in [j for j in self._waiting if older(j)]:
            self._waiting.remove(j)
            j.cancelled = True
            j.error = Superseded(f"superseded by request {job.seq:g} of client {job.client!r}")
            j.done.set()
            self.counts["superseded"] += 1
        r = self._running
        if r is not None and r.quality == "fine" and older(r) and not r.cancelled:
            r.cancelled = True
            self.counts["cancelled"] += 1

    def _work(self) -> None:
        while True:
            with self._cond:
                while not self._waiting and not self._closed:
                    self._cond.wait()
                if self._closed and not self._waiting:
                    return
                # drafts (a pointer being dragged) before fine images, each kind oldest first
                job = next((j for j in self._waiting if j.quality == "draft"), self._waiting[0])
                self._waiting.remove(job)
                self._running = job
            try:
                job.check()
                job.result = job.run(job)
                self.counts["rendered"] += 1
            except BaseException as exc:  # handed to the waiting request thread
                job.error = exc
            finally:
                with self._cond:
                    self._running = None
                job.done.set()

    def close(self) -> None:
        """Stop the worker once the waiting jobs are done; later submissions are refused."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()
