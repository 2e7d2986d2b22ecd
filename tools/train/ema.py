"""An exponential moving average of a model's weights (the TensorFlow-style "model EMA"):
after every optimiser step each floating-point entry of the state dict (weights and BatchNorm
statistics) moves `1 - d` of the way to the training model's, so the averaged network is a
mean over roughly the last `1 / (1 - d)` steps. The decay d is (1 + n) / (10 + n) at step n
until that reaches `decay` (for 0.997, at step 2,990: some 130 epochs of 23 steps). It is the
averaged network that is scored each epoch, kept and exported: on a small set it is less tied
to the last batches than the training weights. No random draws, so a run stays reproducible.
"""
import copy

import torch


class Ema:
    def __init__(self, model, decay):
        if not 0.0 < decay < 1.0:
            raise ValueError(f"the EMA decay is a fraction in (0, 1) (got {decay})")
        self.decay = decay
        self.steps = 0
        self.model = copy.deepcopy(model).eval()
        for p in self.model.parameters():
            p.requires_grad_(False)

    @torch.no_grad()
    def update(self, model):
        """One step. The first steps average less (the warm-up above), so the start's random
        decoder does not linger."""
        self.steps += 1
        d = min(self.decay, (1.0 + self.steps) / (10.0 + self.steps))
        mine, theirs = self.model.state_dict(), model.state_dict()
        for k, e in mine.items():
            if e.dtype.is_floating_point:
                e.mul_(d).add_(theirs[k].detach(), alpha=1.0 - d)
            else:
                e.copy_(theirs[k])
