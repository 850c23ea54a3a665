"""Passes over chunks in threads (funcnets.learn.sources.protocol.in_order): the serial sum, bit for bit.

Oracles: the same pass with threads off, and the order and count of the chunks read.
"""

import threading

import numpy as np
import pytest

from funcnets.learn.sources import protocol
from funcnets.learn.sources.arrays import IterableSource


class _Moments:
    """A chunk's X^T X (its values as rows of 3) and sum; notes the threads that ran it."""

    def __init__(self, threadsafe):
        self.threadsafe, self.threads = threadsafe, set()

    def __call__(self, chunk):
        self.threads.add(threading.get_ident())
        x = chunk["x"].reshape(-1, 3)
        # einsum, not BLAS: the same numbers whatever threads a BLAS would use
        return protocol.Sums(gram=np.einsum("ri,rj->ij", x, x), total=float(np.sum(x)), n=len(x))


def _chunks(seed=0, n_chunks=23):
    rng = np.random.default_rng(seed)
    return [{"x": rng.standard_normal(3 * rng.integers(5, 40)) * 10.0 ** rng.integers(-8, 8, 1)}
            for _ in range(n_chunks)]


@pytest.mark.parametrize("cores", [2, 5])
def test_a_threadsafe_pass_gives_the_serial_sum_bit_for_bit(monkeypatch, cores):
    chunks = _chunks()
    serial = IterableSource(lambda: iter(chunks)).reduce(_Moments(False))
    monkeypatch.setattr(protocol, "cores", lambda: cores)
    func = _Moments(True)
    threaded = IterableSource(lambda: iter(chunks)).reduce(func)
    assert func.threads and threading.get_ident() not in func.threads  # it ran in the worker threads
    assert threaded["n"] == serial["n"]
    assert threaded["total"] == serial["total"]  # the same order of additions: equal, not close
    np.testing.assert_array_equal(threaded["gram"], serial["gram"])


def test_threads_keep_the_order_and_read_a_bounded_window_ahead(monkeypatch):
    monkeypatch.setattr(protocol, "cores", lambda: 3)
    read, done = [], []
    gate = threading.Event()

    def chunks():
        for k in range(20):
            read.append(k)
            yield k

    def func(k):
        if k == 0:
            gate.wait(5)  # the first chunk holds: the reader must stop at its window
        return k

    results = protocol.in_order(func, chunks())
    head = []
    reader = threading.Thread(target=lambda: head.append(next(results)))
    reader.start()
    reader.join(0.5)
    assert len(read) <= 2 * 3 + 1  # two chunks a thread ahead, while the first is not done
    gate.set()
    reader.join(5)
    done = head + list(results)
    assert done == list(range(20)) and read == list(range(20))


def test_a_failing_chunk_raises_in_the_caller(monkeypatch):
    monkeypatch.setattr(protocol, "cores", lambda: 2)

    def func(k):
        if k == 7:
            raise ValueError("chunk 7 is bad")
        return k

    with pytest.raises(ValueError, match="chunk 7"):
        list(protocol.in_order(func, iter(range(12))))
