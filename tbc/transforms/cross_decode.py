"""`CrossDecode`: a TorchRL Transform that turns teacher states into student target states."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.data import Composite, Unbounded
from torchrl.envs.transforms import Transform

__all__ = ["CrossDecode"]


class CrossDecode(Transform):
    """Cross-decode a teacher's ``observation ⊕ desired_goal`` into the student's feature space.

    The paired autoencoder encodes the teacher state into the shared latent space and decodes it with the
    student's decoder. The decoded student features are written to ``out_key``; named slices of them
    (e.g. the target grasp centre) to their own keys. Usable on a teacher env (``TransformedEnv``), on a
    replay buffer (as a buffer transform) or standalone (``transform(td)``).

    Args:
        model: A :class:`~tbc.models.PairedAutoencoder`.
        direction: ``"a_to_b"`` (teacher is robot a) or ``"b_to_a"``.
        in_keys: Teacher keys concatenated in order (default ``observation``, ``desired_goal``).
        out_key: Key of the decoded student features.
        parts: ``{key: (start, stop)}`` slices of the decoded features written as extra keys.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tbc.models import PairedAutoencoder
        >>> from tbc.transforms import CrossDecode
        >>> ae = PairedAutoencoder(5, 7)
        >>> t = CrossDecode(ae, parts={"target_grasp_centre": (0, 3)})
        >>> td = t(TensorDict({"observation": torch.randn(4, 2), "desired_goal": torch.randn(4, 3)}, [4]))
        >>> td["student_target"].shape, td["target_grasp_centre"].shape
        (torch.Size([4, 7]), torch.Size([4, 3]))
    """

    def __init__(
        self,
        model: torch.nn.Module,
        *,
        direction: str = "a_to_b",
        in_keys: Sequence[NestedKey] = ("observation", "desired_goal"),
        out_key: NestedKey = "student_target",
        parts: Mapping[NestedKey, tuple[int, int]] | None = None,
    ) -> None:
        if direction not in ("a_to_b", "b_to_a"):
            raise ValueError(f"direction must be 'a_to_b' or 'b_to_a', got {direction!r}")
        parts = dict(parts or {})
        n_in = model.n_a if direction == "a_to_b" else model.n_b
        n_out = model.n_b if direction == "a_to_b" else model.n_a
        for key, span in parts.items():
            if not (isinstance(span, Sequence) and len(span) == 2 and 0 <= span[0] < span[1] <= n_out):
                raise ValueError(f"parts[{key!r}] must be (start, stop) with 0 <= start < stop <= {n_out}, got {span!r}")
        super().__init__(in_keys=list(in_keys), out_keys=[out_key, *parts])
        self.model = model
        self.direction = direction
        self.out_key = out_key
        self.parts = {k: (int(a), int(b)) for k, (a, b) in parts.items()}
        self.n_in, self.n_out = int(n_in), int(n_out)

    @torch.no_grad()
    def decode(self, features: torch.Tensor) -> torch.Tensor:
        """Decode a ``[..., n_in]`` teacher feature tensor to ``[..., n_out]`` student features."""
        if features.shape[-1] != self.n_in:
            raise ValueError(f"teacher features have {features.shape[-1]} entries, the model expects {self.n_in}")
        flat = features.reshape(-1, self.n_in).to(torch.float32)
        fn = self.model.cross_a_to_b if self.direction == "a_to_b" else self.model.cross_b_to_a
        return fn(flat).reshape(*features.shape[:-1], self.n_out).to(features.dtype)

    def _decode_into(self, td: TensorDictBase) -> TensorDictBase:
        feats = torch.cat([td.get(k) for k in self.in_keys], dim=-1)
        decoded = self.decode(feats)
        td.set(self.out_key, decoded)
        for key, (a, b) in self.parts.items():
            td.set(key, decoded[..., a:b])
        return td

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        return self._decode_into(next_tensordict)

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._decode_into(tensordict_reset)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return self._decode_into(tensordict)

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        return tensordict

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        ref = observation_spec[self.in_keys[0]]
        observation_spec[self.out_key] = Unbounded((*ref.shape[:-1], self.n_out), dtype=ref.dtype, device=ref.device)
        for key, (a, b) in self.parts.items():
            observation_spec[key] = Unbounded((*ref.shape[:-1], b - a), dtype=ref.dtype, device=ref.device)
        return observation_spec

    def __repr__(self) -> str:
        return f"{type(self).__name__}(direction={self.direction}, {self.n_in} -> {self.n_out}, out={self.out_keys})"

    def extra_state(self) -> dict[str, Any]:
        return {"direction": self.direction, "parts": self.parts}
