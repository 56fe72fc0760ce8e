"""The weight of a behaviour-cloning loss over training: constant, or annealed linearly or exponentially."""

from __future__ import annotations

from typing import Any, Literal

from torch import nn

__all__ = ["BCWeightSchedule"]

_SCHEDULE_KINDS = ("constant", "linear", "exponential")


class BCWeightSchedule(nn.Module):
    """Weight of the behaviour-cloning loss as a function of the number of updates.

    * ``"constant"``: ``w = initial``.
    * ``"linear"``: from ``initial`` to ``final`` over ``num_steps`` calls of :meth:`step`, then
      ``final``.
    * ``"exponential"``: ``w = final + (initial - final) * decay ** step``.

    The step counter is saved in ``state_dict()`` (as extra state), so a checkpoint of a loss holding
    the schedule resumes it.

    Args:
        initial: Weight at step 0 (>= 0).
        final: Weight the annealing tends to (>= 0). Defaults to 0. Ignored by ``"constant"``.
        kind: ``"constant"``, ``"linear"`` or ``"exponential"``. Defaults to ``"constant"``.
        num_steps: Length of the linear ramp (required for ``"linear"``).
        decay: Factor per step in ``(0, 1)`` (required for ``"exponential"``).

    Raises:
        ValueError: On an unknown ``kind``, a negative weight, or a missing/invalid ``num_steps``
            or ``decay``.

    Example:
        >>> from tbc.objectives import BCWeightSchedule
        >>> sched = BCWeightSchedule(1.0, 0.0, kind="linear", num_steps=4)
        >>> values = []
        >>> for _ in range(6):
        ...     values.append(sched.value)
        ...     _ = sched.step()
        >>> values
        [1.0, 0.75, 0.5, 0.25, 0.0, 0.0]
        >>> BCWeightSchedule(2.0, kind="exponential", decay=0.5).step(2).value
        0.5
    """

    def __init__(
        self,
        initial: float,
        final: float = 0.0,
        *,
        kind: Literal["constant", "linear", "exponential"] = "constant",
        num_steps: int | None = None,
        decay: float | None = None,
    ) -> None:
        super().__init__()
        if kind not in _SCHEDULE_KINDS:
            raise ValueError(f"kind must be one of {_SCHEDULE_KINDS}, got {kind!r}")
        for name, value in (("initial", initial), ("final", final)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0:
                raise ValueError(f"{name} must be a float >= 0, got {value!r}")
        if kind == "linear" and (
            isinstance(num_steps, bool) or not isinstance(num_steps, int) or num_steps < 1
        ):
            raise ValueError(f"kind='linear' needs num_steps, a positive int; got {num_steps!r}")
        if kind == "exponential" and (
            isinstance(decay, bool) or not isinstance(decay, (int, float)) or not 0 < decay < 1
        ):
            raise ValueError(f"kind='exponential' needs decay in (0, 1), got {decay!r}")
        self.initial = float(initial)
        self.final = float(final)
        self.kind = kind
        self.num_steps = num_steps
        self.decay = None if decay is None else float(decay)
        self.step_count = 0

    @property
    def value(self) -> float:
        """The current weight."""
        if self.kind == "linear":
            frac = min(self.step_count / self.num_steps, 1.0)
            return self.initial + (self.final - self.initial) * frac
        if self.kind == "exponential":
            return self.final + (self.initial - self.final) * self.decay**self.step_count
        return self.initial

    def step(self, n: int = 1) -> BCWeightSchedule:
        """Advance the schedule by ``n`` updates (returns ``self``).

        Raises:
            ValueError: If ``n`` is not a non-negative int.
        """
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise ValueError(f"n must be a non-negative int, got {n!r}")
        self.step_count += n
        return self

    def get_extra_state(self) -> dict[str, Any]:
        return {"step_count": self.step_count}

    def set_extra_state(self, state: dict[str, Any]) -> None:
        self.step_count = int(state["step_count"])

    def extra_repr(self) -> str:
        return (
            f"kind={self.kind!r}, initial={self.initial}, final={self.final}, "
            f"num_steps={self.num_steps}, decay={self.decay}, step_count={self.step_count}"
        )
