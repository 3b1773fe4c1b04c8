"""Mutated real worlds load to a sound Scene or raise the project's own errors, nothing else.

A bounded run of the fuzzer's mutation operators over the worlds in ``conftest.SHARED_VRML``
(skipped when that folder is absent): hypothesis draws a world, up to four operators and
every choice they make, and the mutated text is loaded in this process with
``clraster.scene.vrml.loads(text, path_of_the_original)``, so that inlines and textures
resolve next to the original file.  Only the operators flagged ``in_process`` are used
(``vrml_fuzzing.IN_PROCESS``); the others (exponential DEF/USE, devices, FIFOs, gzip) are
left to ``benchmarks/fuzz.py``, which runs each case in a capped child process.

A sound Scene has finite numbers (within float32, as the renderer holds them) and indices in
range; an error or warning is one printable line of bounded length
(``vrml_fuzzing.scene_problems``, ``message_problems``).

The operators and checks live in ``benchmarks/vrml_fuzzing.py``, beside the fuzzer that
runs them at length; this module puts that folder on ``sys.path`` to import them (the fuzzer
is a standalone script and must not depend on the test suite).

Each example runs under a time alarm and an address-space cap, so that a hang or a huge
allocation fails this test with a clear message instead of stalling or swapping the machine.
Derandomized and without the shrink phase: the same examples every run, bounded in time."""
import gzip
import resource
import signal
import sys
import time
from contextlib import contextmanager

import pytest
from hypothesis import HealthCheck, Phase, given, note, settings
from hypothesis import strategies as st

import clraster
from clraster.scene.vrml import loads
from conftest import ROOT, SHARED_VRML

sys.path.insert(0, str(ROOT / "benchmarks"))
import vrml_fuzzing  # noqa: E402

#: a mutated world's load may take this long before it counts as a hang
EXAMPLE_SECONDS = 10
#: address space an example may add to this process before MemoryError
EXAMPLE_BYTES = 2 << 30
EXAMPLES = 200


def _world_files():
    if not SHARED_VRML.is_dir():
        return []
    return sorted(p for p in SHARED_VRML.rglob("*")
                  if p.is_file() and p.name.endswith((".wrl", ".wrl.gz", ".wrz")))


WORLDS = _world_files()
pytestmark = pytest.mark.skipif(not WORLDS, reason=f"no real-world VRML files at {SHARED_VRML}")


class ExampleTimeout(Exception):
    """A mutated world took longer than EXAMPLE_SECONDS to load."""


def _address_space_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[0]) * resource.getpagesize()


@contextmanager
def bounded(seconds, extra_bytes):
    """Run the block with an alarm after ``seconds`` and an address-space cap of the
    current size plus ``extra_bytes``; both are lifted again afterwards."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    cap = _address_space_bytes() + extra_bytes
    if hard != resource.RLIM_INFINITY:
        cap = min(cap, hard)

    def on_alarm(signum, frame):
        raise ExampleTimeout(f"load ran past {seconds} s")
    previous = signal.signal(signal.SIGALRM, on_alarm)
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))
        signal.signal(signal.SIGALRM, previous)


def _read_world(path):
    data = path.read_bytes()
    return gzip.decompress(data) if data[:2] == b"\x1f\x8b" else data


@settings(max_examples=EXAMPLES, derandomize=True, database=None, deadline=None,
          phases=[Phase.explicit, Phase.generate],
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(world=st.sampled_from(WORLDS or [SHARED_VRML]), rng=st.randoms(use_true_random=False),
       n_ops=st.integers(1, 4))
def test_mutated_worlds_load_or_raise_project_errors(world, rng, n_ops):
    context = vrml_fuzzing.Context(own_name=world.name)
    data, ops = vrml_fuzzing.mutate(_read_world(world), rng, n_ops, vrml_fuzzing.IN_PROCESS,
                                    context)
    note(f"world {world.relative_to(SHARED_VRML)}, operators: {'; '.join(ops)}")
    text = data.decode("utf-8", errors="replace")
    t0 = time.perf_counter()
    with bounded(EXAMPLE_SECONDS, EXAMPLE_BYTES):
        try:
            scene = loads(text, str(world))
            messages = [str(w) for w in scene.warnings]
        except clraster.ClrasterError as exc:
            scene, messages = None, [str(exc)]
            assert messages[0]
    # the alarm's exception may have been caught inside the loader: check the clock too
    assert time.perf_counter() - t0 < EXAMPLE_SECONDS, "load ran past the time limit"
    for message in messages:
        assert not vrml_fuzzing.message_problems(message), vrml_fuzzing.message_problems(message)
    if scene is not None:
        problems = vrml_fuzzing.scene_problems(scene)
        assert not problems, problems
