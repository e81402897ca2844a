"""Train minigan's conditional DC-GAN in torch: the twin modules on a CPU, a GPU, or several GPUs.

For when the CPU is not enough (the paper's 56,880 NTU samples for 200 epochs). The models are the
twins of `minigan.models.torch_twin`, the step is minigan's (`minigan.train.loop.train_step`) line
for line, and the file read and written is the one of `minigan export` / `minigan import`:

    minigan export runs/tiny --to torch runs/tiny.pt                      # continue a minigan run ...
    python examples/train_torch.py --init runs/tiny.pt --epochs 80 --out runs/tiny_more.pt
    python examples/train_torch.py --preset paper --data data/ntu60.npz \\
        --out runs/paper.pt --device cuda                                # ... or start from a preset
    torchrun --standalone --nproc_per_node 4 examples/train_torch.py --preset paper \\
        --data data/ntu60.npz --out runs/paper.pt --device cuda --sync-bn # several GPUs, one machine
    minigan import runs/paper.pt --to runs/paper                          # back for sample, evaluate
    minigan sample --checkpoint runs/paper --action 23

A fresh start draws its weights with minigan (DC-GAN's initialisation, the run's seed), so it begins
where `minigan train` would. The run's file is written at every epoch's end and at the last step
(on rank 0 only; atomically), and `--init` on it continues, mid-epoch included.

Under `torchrun` each of the W processes holds a replica of G and D in DistributedDataParallel and
takes 1/W of every batch: `batch_size` stays the global batch, so W must divide it. Gradients are
averaged across processes in each backward pass. Without `--sync-bn` each process normalises with
the statistics of its own slice of the batch (and D's running statistics are rank 0's); with it,
`SyncBatchNorm` uses those of the whole batch, as one device would (CUDA only).
"""
import argparse
import contextlib
import os
import pathlib
import sys
import time

import numpy as np

from minigan.data.codec import Codec
from minigan.data.dataset import PseudoImageDataset
from minigan.models.torch_twin import require_torch, twins_of_config
from minigan.train import GANTrainer, codec_info, get_preset, load_training_data
from minigan.train.average import STANDING_BATCH_SIZE, STANDING_BATCHES
from minigan.train.bone_penalty import EPS as BONE_EPS
from minigan.train.bone_penalty import BonePenalty
from minigan.train.mode_seeking import EPS as SEEKING_EPS
from minigan.train.mode_seeking import paired_labels, share_pairs
from minigan.train.presets import TrainConfig
from minigan.train.torch_checkpoint import FORMAT, check_torch_state, export_checkpoint


def parse_args(argv=None):
    p = argparse.ArgumentParser(description="Train minigan's GAN in torch on a CPU, a GPU or several GPUs.")
    start = p.add_mutually_exclusive_group(required=True)
    start.add_argument("--init", metavar="FILE.pt", help="continue a file of `minigan export` or this script")
    start.add_argument("--preset", choices=["tiny", "paper"], help="start a new run of this preset")
    p.add_argument("--data", metavar="PATH.npz", help="a minigan data cache (default: the run's own data)")
    p.add_argument("--out", required=True, metavar="FILE.pt", help="the file to write (for `minigan import`)")
    p.add_argument("--epochs", type=int, help="the total number of epochs to reach (default: the config's)")
    p.add_argument("--steps", type=int, help="stop after this many steps of this invocation (a quick check)")
    new = p.add_argument_group("a new run's hyper-parameters (with --preset; default: the preset's)")
    new.add_argument("--seed", type=int, help="the seed of the weights (and of the shuffles and z)")
    new.add_argument("--batch-size", type=int, help="the global batch size, divided among the processes")
    new.add_argument("--width", type=int, help="generator width (paper: 512)")
    new.add_argument("--d-width", type=int, help="discriminator width (paper: 64)")
    new.add_argument("--dim-z", type=int, help="latent dimension (paper: 100)")
    p.add_argument("--device", default="cpu", help="cpu, cuda or cuda:N (torchrun: cuda is cuda:LOCAL_RANK)")
    p.add_argument("--sync-bn", action="store_true", help="batch statistics over all processes (CUDA only)")
    return p.parse_args(argv)


# -- the step -------------------------------------------------------------------------------------
def bone_penalty(torch, codec_info, weight, dtype):
    """`weight` x minigan's bone-stretch penalty (`minigan/train/bone_penalty.py`) as a torch function
    of the generated images (N, 3, 64, 64); None when the run has none (weight 0)."""
    if not weight:
        return None
    reference = BonePenalty(Codec.from_info(codec_info), np.float64)
    P = torch.from_numpy(reference.P).to(dtype)  # (64, 24)
    half_span = torch.from_numpy(reference.half_span).to(dtype)[None, :, None, None]  # (1, 3, 1, 1)

    def penalty(images):
        P_, s_ = P.to(images.device), half_span.to(images.device)
        lengths = 100 * torch.sqrt(((images @ P_) * s_).pow(2).sum(1) + BONE_EPS / 1e4)  # (N, 64, 24) cm
        return weight * (lengths - lengths.mean(1, keepdim=True)).pow(2).mean()

    return penalty


def mode_seeking(torch, weight):
    """`weight` x minigan's mode-seeking term (`minigan/train/mode_seeking.py`) as a torch function of
    the fakes and their codes, pairs (i, i + N // 2); None when the run has none (weight 0)."""
    if not weight:
        return None

    def term(images, z):
        P = len(images) // 2
        a = (images[:P] - images[P:2 * P]).abs().flatten(1).mean(1)  # (P,)
        b = (z[:P] - z[P:2 * P]).abs().mean(1)  # (P,)
        return weight * (1 / (a / b + SEEKING_EPS)).mean()

    return term


def r1_penalty(torch, D, x, y, gamma):
    """Add the gradient of minigan's R1 penalty (`minigan/train/r1.py`) to D's: here by torch's double
    backward. D's running statistics are left as they were, as minigan leaves them."""
    norms = [m for m in D.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
    saved = [(m.running_mean.clone(), m.running_var.clone(), m.num_batches_tracked.clone()) for m in norms]
    x = x.detach().requires_grad_(True)
    (g,) = torch.autograd.grad(D(x, y, logits=True).sum(), x, create_graph=True)  # (N, 3, 64, 64)
    (0.5 * gamma * g.pow(2).sum() / len(x)).backward()
    with torch.no_grad():
        for m, (mean, var, count) in zip(norms, saved):
            m.running_mean.copy_(mean)
            m.running_var.copy_(var)
            m.num_batches_tracked.copy_(count)


def train_step(torch, G, D, opt_g, opt_d, x, y, z, d_no_sync=contextlib.nullcontext, penalty=None,
               y_wrong=None, mismatch=0.0, seeking=None, r1_gamma=0.0, noise=None):
    """One D update then one G update, as `minigan.train.loop.train_step`. Shapes: x (N, 3, 64, 64),
    y (N,) int64, z (N, dim_z). Returns the losses and mean D outputs as 0-d tensors (no device sync).

    `d_no_sync`: D's `no_sync` under DistributedDataParallel. The G step's backward through D fills
    D's gradients too; nobody uses them (the next D step zeroes them), so they are not all-reduced.
    `penalty`: a function of the fakes added to G's loss (`bone_penalty`), or None.
    `y_wrong`: labels unlike y (N,), or None; D also learns to call x with them fake, weight `mismatch`.
    `seeking`: the mode-seeking term (`mode_seeking`), or None; G is then asked for paired labels.
    `r1_gamma` > 0: D's step also takes the R1 penalty's gradient with this gamma (`r1_penalty`).
    `noise`: the draws of G's joint noise (N, 3, 64, 25) when the run has `g_noise` (`noise_draws`).
    """
    bce = torch.nn.functional.binary_cross_entropy
    ones = torch.ones(len(y), dtype=x.dtype, device=x.device)  # (N,)
    zeros = torch.zeros(len(y), dtype=x.dtype, device=x.device)  # (N,)

    # D step: each forward is followed by its backward, as in minigan and as DDP requires.
    opt_d.zero_grad()
    p_real = D(x, y)  # (N,)
    loss_real = bce(p_real, ones)
    loss_real.backward()
    loss_d = loss_real
    if y_wrong is not None:  # the matching-aware term, after the real batch as in minigan
        loss_wrong = mismatch * bce(D(x, y_wrong), zeros)
        loss_wrong.backward()
        loss_d = loss_d + loss_wrong
    y_fake = y
    if seeking is not None:  # each label twice, as minigan asks
        y_fake = torch.from_numpy(paired_labels(y.cpu().numpy())).to(y.device)
    fake = G(z, y_fake, noise)  # (N, 3, 64, 64); its graph is kept for the G step
    p_fake = D(fake.detach(), y_fake)  # (N,)
    loss_fake = bce(p_fake, zeros)
    loss_fake.backward()
    if r1_gamma:
        r1_penalty(torch, D, x, y, r1_gamma)
    opt_d.step()

    # G step: the same fakes, scored by the updated D, labelled 1.
    opt_g.zero_grad()
    with d_no_sync():
        loss_g = bce(D(fake, y_fake), ones)
        total = loss_g if penalty is None else loss_g + penalty(fake)
        (total if seeking is None else total + seeking(fake, z)).backward()
    opt_g.step()
    return {"loss_d": (loss_d + loss_fake).detach(), "loss_g": loss_g.detach(),
            "d_real": p_real.detach().mean(), "d_fake": p_fake.detach().mean()}


def noise_draws(torch, n, paired, generator, dtype):
    """The draws of G's joint noise for n samples, (n, 3, 64, 25), as `GANTrainer.step` makes them:
    with the mode-seeking term (`paired`) sample i + n // 2 has the draws of sample i."""
    noise = torch.randn(n, 3, 64, 25, generator=generator, dtype=dtype)  # (n, 3, 64, 25)
    return share_pairs(noise) if paired else noise


def update_average(torch, average, model, decay):
    """In place, as `minigan.train.average.update_average`: parameters only, BN statistics are measured."""
    with torch.no_grad():
        for pa, p in zip(average.parameters(), model.parameters()):
            pa += (1.0 - decay) * (p - pa)


def standing_statistics(torch, generator, seed, num_classes, dim_z):
    """As `minigan.train.average.standing_statistics`, with the same z (numpy, seeded with `seed`), so
    the averaged generator's BN statistics are the ones minigan would measure for these weights."""
    rng = np.random.default_rng(seed)
    norms = [m for m in generator.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
    momenta, was_training = [m.momentum for m in norms], generator.training
    param = next(generator.parameters())
    labels = np.arange(STANDING_BATCH_SIZE) % num_classes  # (B,)
    try:
        for m in norms:
            m.reset_running_stats()
            m.momentum = None  # torch's cumulative average: each batch counts 1 / n_batches
        generator.train()
        with torch.no_grad():
            for _ in range(STANDING_BATCHES):
                z = rng.standard_normal((STANDING_BATCH_SIZE, dim_z))  # (B, dim_z)
                generator(torch.from_numpy(z).to(param.device, param.dtype),
                          torch.from_numpy(labels).to(param.device))
                labels = np.roll(labels, 1)
    finally:
        for m, momentum in zip(norms, momenta):
            m.momentum = momentum
        generator.train(was_training)


# -- the run --------------------------------------------------------------------------------------
class TorchRun:
    """G, D (DDP-wrapped when `distributed`), the averaged G, both Adam states and the counters."""

    def __init__(self, torch, state, device="cpu", distributed=False, sync_bn=False):
        check_torch_state(state)
        self.torch, self.device = torch, torch.device(device)
        self.config = TrainConfig.from_dict(state["config"])
        self.data, self.num_classes = state["data"], int(state["num_classes"])
        G, D = twins_of_config(torch, self.config, self.num_classes, self.data)
        G.load_state_dict(state["G"])
        D.load_state_dict(state["D"])
        self.G_avg = None
        if state["G_avg"] is not None:
            self.G_avg, _ = twins_of_config(torch, self.config, self.num_classes, self.data)
            self.G_avg.load_state_dict(state["G_avg"])
            self.G_avg.to(self.device)
        if sync_bn:
            G, D = (torch.nn.SyncBatchNorm.convert_sync_batchnorm(m) for m in (G, D))
        self.G, self.D = G.to(self.device), D.to(self.device)
        # The optimisers are made over the unwrapped modules' parameters, the order the file numbers them in.
        betas = (self.config.beta1, self.config.beta2)
        self.opt_g = torch.optim.Adam(self.G.parameters(), lr=self.config.lr, betas=betas)
        self.opt_d = torch.optim.Adam(self.D.parameters(), lr=self.config.lr, betas=betas)
        self.opt_g.load_state_dict(state["opt_g"])  # moves the moments to the parameters' device
        self.opt_d.load_state_dict(state["opt_d"])
        self.epoch, self.iteration = int(state["epoch"]), int(state["iteration"])
        order = state["epoch_order"]
        self.epoch_order = None if order is None else order.cpu().numpy()
        self.epoch_batch = int(state["epoch_batch"])
        self.G_step, self.D_step, self.d_no_sync = self.G, self.D, contextlib.nullcontext
        dtype = getattr(torch, self.config.dtype)
        self.penalty = bone_penalty(torch, self.data, self.config.bone_weight, dtype)  # None: no penalty
        self.seeking = mode_seeking(torch, self.config.g_mode_seeking)  # None: no mode-seeking term
        if distributed:
            if self.config.d_r1:  # DistributedDataParallel has no double backward
                raise ValueError("the R1 penalty (d_r1) is not supported under torchrun: train on one device")
            ids = [self.device.index] if self.device.type == "cuda" else None
            self.G_step = torch.nn.parallel.DistributedDataParallel(self.G, device_ids=ids)
            self.D_step = torch.nn.parallel.DistributedDataParallel(self.D, device_ids=ids)
            self.d_no_sync = self.D_step.no_sync

    def step(self, x, y, z, y_wrong=None, noise=None):
        """One step; `y_wrong` (labels unlike y) is needed when the run has `d_mismatch`, `noise` (the
        joint noise's draws, `noise_draws`) when it has `g_noise`."""
        if bool(self.config.d_mismatch) != (y_wrong is not None):
            raise ValueError(f"TorchRun.step: d_mismatch is {self.config.d_mismatch}: pass y_wrong "
                             "exactly when it is on")
        if bool(self.config.g_noise) != (noise is not None):
            raise ValueError(f"TorchRun.step: g_noise is {self.config.g_noise}: pass noise exactly when "
                             "it is on")
        stats = train_step(self.torch, self.G_step, self.D_step, self.opt_g, self.opt_d, x, y, z,
                           self.d_no_sync, self.penalty, y_wrong, self.config.d_mismatch, self.seeking,
                           self.config.r1_gamma_at(self.iteration), noise)  # lazy R1, as minigan's
        if self.G_avg is not None:
            update_average(self.torch, self.G_avg, self.G, self.config.ema)
        return stats

    def state(self):
        """The run as the file of `minigan export` (CPU tensors); the averaged G's statistics measured."""
        torch = self.torch
        if self.G_avg is not None:
            standing_statistics(torch, self.G_avg, self.config.seed, self.num_classes, self.config.dim_z)

        def cpu(sd):
            return {k: v.detach().cpu().clone() for k, v in sd.items()}

        def cpu_opt(sd):
            return {"state": {i: cpu(s) for i, s in sd["state"].items()}, "param_groups": sd["param_groups"]}

        order = None if self.epoch_order is None else torch.from_numpy(np.asarray(self.epoch_order, np.int64))
        return {
            "format": FORMAT, "config": self.config.to_dict(), "data": self.data,
            "num_classes": self.num_classes, "G": cpu(self.G.state_dict()), "D": cpu(self.D.state_dict()),
            "G_avg": None if self.G_avg is None else cpu(self.G_avg.state_dict()),
            "opt_g": cpu_opt(self.opt_g.state_dict()), "opt_d": cpu_opt(self.opt_d.state_dict()),
            "epoch": self.epoch, "iteration": self.iteration,
            "epoch_order": order, "epoch_batch": self.epoch_batch,
            "rng": None,  # minigan's run generator did not draw here; import seeds a fresh one
        }


def initial_state(torch, args):
    """The run to train and its dataset: the --init file, or a new run of --preset drawn by minigan."""
    if args.init:
        state = torch.load(args.init, map_location="cpu", weights_only=True)
        check_torch_state(state, args.init)
        config = TrainConfig.from_dict(state["config"])
        if args.data:
            dataset = PseudoImageDataset.load(args.data)
        else:
            dataset = load_training_data(config, progress=False)
        info = codec_info(dataset)
        if info["actions"] != state["data"]["actions"] or info["scaler"] != state["data"]["scaler"]:
            raise ValueError(f"{args.data or config.data}: not the run's data (its actions or scaler differ)")
    else:
        config = get_preset(args.preset, data=args.data, seed=args.seed, batch_size=args.batch_size,
                            width=args.width, d_width=args.d_width, dim_z=args.dim_z)
        dataset = load_training_data(config, progress=False)
        ck = GANTrainer(config, dataset.num_classes).to_checkpoint(codec_info(dataset))
        state = export_checkpoint(torch, ck)
    # --epochs extends the run; --data, if given, is the run's data from now on (for `minigan evaluate`).
    config = TrainConfig.from_dict(state["config"]).replace(epochs=args.epochs, data=args.data)
    state["config"] = config.to_dict()
    return state, dataset


def save(torch, state, path):
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    torch.save(state, tmp)
    os.replace(tmp, path)  # atomic: a crash while writing keeps the previous file


def setup_distributed(torch, device):
    """(rank, world size, device): torchrun's environment when present, else one process."""
    if "RANK" not in os.environ:
        return 0, 1, device
    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    if device.startswith("cuda"):
        device = f"cuda:{local_rank}"
        torch.cuda.set_device(device)
    torch.distributed.init_process_group("nccl" if device.startswith("cuda") else "gloo")
    return torch.distributed.get_rank(), torch.distributed.get_world_size(), device


def train(torch, run, dataset, rank=0, world=1, max_steps=None, out=None, log=print):
    """Train `run` to `run.config.epochs` (or for `max_steps` steps); rank 0 writes `out` at each
    epoch's end and at the last step. Every process walks the same shuffled order and takes its slice."""
    config = run.config
    train_set = dataset.split("train") if np.any(~dataset.is_train) else dataset
    images = torch.from_numpy(train_set.images.astype(config.dtype, copy=False))  # (n_train, 3, 64, 64)
    labels = torch.from_numpy(train_set.labels.astype(np.int64))  # (n_train,)
    if config.batch_size % world:
        raise ValueError(f"batch size {config.batch_size} is not divisible by the {world} processes")
    local = config.batch_size // world
    n_batches = len(images) // config.batch_size  # drop_last, as minigan
    if n_batches == 0:
        raise ValueError(f"batch size {config.batch_size} is larger than the {len(images)} training samples")
    seed = np.random.default_rng([config.seed, rank, run.iteration]).integers(2**62)
    z_gen = torch.Generator().manual_seed(int(seed))  # z: different on every process and every resume
    steps, start, stats = 0, time.perf_counter(), {}
    while run.epoch < config.epochs and (max_steps is None or steps < max_steps):
        if run.epoch_order is None:
            run.epoch_order = np.random.default_rng([config.seed, run.epoch]).permutation(len(images))
            run.epoch_batch = 0
        while run.epoch_batch < n_batches and (max_steps is None or steps < max_steps):
            first = run.epoch_batch * config.batch_size + rank * local
            idx = torch.from_numpy(run.epoch_order[first:first + local])  # (local,)
            x = images[idx].to(run.device, non_blocking=True)  # (local, 3, 64, 64)
            y = labels[idx].to(run.device, non_blocking=True)  # (local,)
            z = torch.randn(local, config.dim_z, generator=z_gen, dtype=images.dtype)  # (local, dim_z)
            z = z.to(run.device)
            y_wrong = None
            if config.d_mismatch:  # another class for every sample, drawn after z as minigan does
                shift = torch.randint(1, run.num_classes, (local,), generator=z_gen).to(run.device)
                y_wrong = (y + shift) % run.num_classes  # (local,)
            noise = None
            if config.g_noise and run.iteration < config.g_noise_from:  # held off: zeros, nothing drawn
                noise = torch.zeros(local, 3, 64, 25, dtype=images.dtype, device=run.device)
            elif config.g_noise:  # the joint noise's draws, last, as minigan draws them
                noise = noise_draws(torch, local, bool(config.g_mode_seeking), z_gen, images.dtype)
                noise = noise.to(run.device)
            stats = run.step(x, y, z, y_wrong, noise)
            run.iteration += 1
            run.epoch_batch += 1
            steps += 1
        if run.epoch_batch == n_batches:
            run.epoch += 1
            run.epoch_order, run.epoch_batch = None, 0
        if rank == 0:
            values = " ".join(f"{k} {float(v):.3f}" for k, v in stats.items())  # one device sync per epoch
            log(f"epoch {run.epoch}/{config.epochs} iteration {run.iteration} {values} "
                f"({time.perf_counter() - start:.1f} s)")
            if out is not None:
                save(torch, run.state(), out)
    return run


def main(argv=None):
    args = parse_args(argv)
    torch = require_torch("examples/train_torch.py")
    rank, world, device = setup_distributed(torch, args.device)
    try:
        if device.startswith("cuda"):
            torch.backends.cudnn.benchmark = True  # fixed shapes: let cuDNN pick its fastest convolutions
        state, dataset = initial_state(torch, args)
        distributed = "RANK" in os.environ  # under torchrun, even with one process
        run = TorchRun(torch, state, device, distributed=distributed, sync_bn=args.sync_bn)
        train(torch, run, dataset, rank, world, max_steps=args.steps, out=args.out)
    finally:
        if torch.distributed.is_available() and torch.distributed.is_initialized():
            torch.distributed.destroy_process_group()
    if rank == 0:
        print(f"wrote {args.out}: `minigan import {args.out} --to RUN` makes a run folder of it")
    return 0


if __name__ == "__main__":
    sys.exit(main())
