"""Contact candidates: points on the palmar side of the hand's collision surfaces.

They are laid out by the tactile layout's rule (`hand_models.tactile_layout`) on the palm box
and every phalanx capsule, facing the sidecar's tactile faces (the side the hand grasps with),
with grids of the optimiser's own sizes.
"""

from __future__ import annotations

import dataclasses

import torch

from hand_models import HandSpec
from hand_models.tactile_layout import TactileLayout


@dataclasses.dataclass(frozen=True, eq=False)
class ContactCandidates:
    """C candidate points: p_LC (C, 3) each in the frame of its link, link (C,) the link's index
    in `HandSpec.link_names`."""

    p_LC: torch.Tensor
    link: torch.Tensor

    @classmethod
    def from_hand(cls, spec: HandSpec, palm_grid: tuple[int, int], phalanx_grid: tuple[int, int],
                  dtype: torch.dtype = torch.float32, device=None) -> ContactCandidates:
        """A `palm_grid` (rows, columns) on the palm and a `phalanx_grid` on each phalanx."""
        if spec.tactile_layout is None:
            raise ValueError(f"hand '{spec.name}': the sidecar has no 'tactile_layout' section, so the "
                             "palmar faces of the links are unknown")
        faces = {section: spec.tactile_layout[section]["face"] for section in ("palm", "phalanx")}
        grids = {"palm": palm_grid, "phalanx": phalanx_grid}
        layout = TactileLayout.from_hand(dataclasses.replace(spec, tactile_layout={
            section: {"grid": [int(n) for n in grids[section]], "face": faces[section]} for section in grids}))
        link_index = {name: i for i, name in enumerate(spec.link_names)}
        links = [link_index[name] for name in layout.link_names]
        return cls(torch.as_tensor(layout.p_LT, dtype=dtype, device=device),
                   torch.as_tensor([links[row] for row in layout.link_row], dtype=torch.long, device=device))

    def __len__(self) -> int:
        return len(self.link)

    def positions(self, X_OL: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
        """p_OC (B, K, 3) of candidates index (B, K) for link poses X_OL (B, L, 4, 4)."""
        link = self.link.to(index.device)[index]  # (B, K)
        X_OC = torch.gather(X_OL, 1, link[..., None, None].expand(-1, -1, 4, 4))
        return (X_OC[..., :3, :3] @ self.p_LC.to(X_OL)[index][..., None])[..., 0] + X_OC[..., :3, 3]
