"""Loader warnings: each kind reported once, with a count and where it was first seen."""
from collections import OrderedDict

from ..errors import printable


class WarningLog:
    def __init__(self):
        self._kinds = OrderedDict()      # kind -> [first message, count]

    def warn(self, kind, message):
        entry = self._kinds.get(kind)
        if entry is None:             # one safe line: escaped control characters, capped
            self._kinds[kind] = [printable(message), 1]
        else:
            entry[1] += 1

    def messages(self):
        return [msg if n == 1 else f"{msg} ({n} times)" for msg, n in self._kinds.values()]
