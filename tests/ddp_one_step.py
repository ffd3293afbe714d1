"""Run by test_train_gan.py under torchrun (2 CPU processes, gloo): one DDP training
step, then each rank writes its generator weights (and, with "adversarial", its style
judge's, which learns in that step too) so the test can compare them."""

import os
import sys

import numpy as np
import torch
import torch.distributed as dist

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from core.train.gan import GanTrainer, _distributed  # noqa: E402


def main(out_dir, judge_mode=None):
    torch.set_num_threads(1)
    d = _distributed()
    rng = np.random.default_rng(0)
    windows = rng.normal(0, 0.5, (24, 64, 25, 2)).astype(np.float32)
    styles = np.arange(24) % 2
    config = {"seed": 0, "batch_size": 2, "windows_per_epoch": 4, "width": 0.25}
    if judge_mode:
        config.update(style_weight=1.0, judge_mode=judge_mode)
    trainer = GanTrainer(windows, styles, ["a", "b"], config, dist=d)
    if judge_mode:
        trainer.train_style_judge()
    before = trainer.G.block1.gcn.weight.detach().clone()
    trainer.train_epoch()
    after = trainer.G.block1.gcn.weight.detach()
    assert not torch.equal(before, after)
    if judge_mode:
        after = torch.cat([after.flatten(), trainer.judge.head.weight.detach().flatten()])
    np.save(os.path.join(out_dir, f"rank{d.get_rank()}.npy"), after.numpy())
    print(f"rank {d.get_rank()} of {d.get_world_size()} ok")
    dist.destroy_process_group()


if __name__ == "__main__":
    main(*sys.argv[1:])
