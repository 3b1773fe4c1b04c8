"""Python's cyclic garbage collector paused while a scene is read.

The parser makes a node, a field table and a record or two per node; the builder a state, a
record and a few tuples per node and shape.  None of them form reference cycles, yet each
pass of the collector walks every object made since the last (and, once in a while, the whole
heap): over a node-heavy file the passes would cost as much as the parse itself.  A load
pauses it from the first character read until the node tree is freed, so that its next pass
sees only what the load leaves (the Scene); parse_text and the Builder pause it too for
their direct callers.  What it would have found is collected once it runs again."""
import contextlib
import gc


@contextlib.contextmanager
def paused():
    """The collector disabled meanwhile (and enabled after, unless it was off before)."""
    collecting = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if collecting:
            gc.enable()
