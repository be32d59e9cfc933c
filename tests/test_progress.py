"""The stages a computation announces reach the listener of its own context: two threads listening
at once each hear their own stages, and a block restores the listener before it."""

from __future__ import annotations

import threading

from studio.serving import progress


def test_two_threads_each_hear_their_own_stages():
    heard: dict[str, list[str]] = {"a": [], "b": []}
    both_listening = threading.Barrier(2, timeout=60)

    def run(name: str) -> None:
        with progress.listening(heard[name].append):
            both_listening.wait()  # both listeners are set before either announces
            for k in range(3):
                progress.stage(f"{name} {k}")
            both_listening.wait()

    threads = [threading.Thread(target=run, args=(n,)) for n in heard]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    assert heard == {"a": ["a 0", "a 1", "a 2"], "b": ["b 0", "b 1", "b 2"]}


def test_a_block_restores_the_listener_before_it():
    outer: list[str] = []
    inner: list[str] = []
    with progress.listening(outer.append):
        progress.stage("one")
        with progress.listening(inner.append):
            progress.stage("two")
        progress.stage("three")
    progress.stage("nobody listens")
    assert outer == ["one", "three"] and inner == ["two"]
