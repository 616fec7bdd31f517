"""Exceptions shared by the plant, the controllers and the runners."""


class Diverged(Exception):
    """A run left its valid envelope; ``time`` [s] and ``reason`` say when and why."""

    def __init__(self, time: float, reason: str) -> None:
        super().__init__(f"diverged at t = {time:.3f} s: {reason}")
        self.time = time
        self.reason = reason
