"""PPO training of the PUL-SLAM agent and its ablations (stable-baselines3).

:func:`train` runs one variant (``baseline``, ``lsd`` or ``full``, see
:mod:`pulslam.training.variants`) on one world with the paper's network
(:mod:`pulslam.policy_net`) and Table 1 hyperparameters, in ``n_envs`` parallel environments,
and writes a run folder (layout in :mod:`pulslam.training.checkpoints`): TensorBoard logs, one
CSV row per episode, atomic checkpoints every ``train.checkpoint_every`` steps and on Ctrl-C,
and the final model. ``resume=True`` continues the newest checkpoint of the folder with the same
settings, timestep count and schedule.

Loading a model file unpickles Python objects (SB3's format): only load files you trust.
:func:`pulslam.explore.policy.load_policy` reads only the weights of the shipped policies.
"""

from __future__ import annotations

import os
import shutil
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from pulslam.atomic import write_json, write_text
from pulslam.config import PulslamConfig
from pulslam.errors import CheckpointError, InvalidArgumentError, ResultsError
from pulslam.outputs import FolderLock, check_output_folder, claim_output_folder
from pulslam.provenance import file_digest
from pulslam.training.callbacks import (
    CheckpointCallback,
    EntropyScheduleCallback,
    EpisodeCsvCallback,
    StopBeforeStep,
    StopFlag,
    StopRequested,
    sigint_requests_stop,
    train_partial_rollout,
)
from pulslam.training.checkpoints import (
    CHECKPOINT_DIR,
    CONFIG_FILE,
    EPISODES_FILE,
    FINAL_META,
    FINAL_MODEL,
    RESUME_FIXED,
    RUN_FILE,
    TB_DIR,
    config_differences,
    git_revision,
    now_utc,
    package_versions,
    read_json,
    restore_checkpoint,
    save_final,
    usable_checkpoint,
)
from pulslam.training.envs import (
    EnvFactory,
    EnvSpec,
    build_env,
    build_eval_env,
    check_n_workers,
    make_vec_env,
    usable_cores,
)
from pulslam.training.episodes import EpisodeWriter
from pulslam.training.evaluation import (
    BEST_META,
    BEST_MODEL,
    EVALUATIONS_FILE,
    GreedyEvalCallback,
)
from pulslam.training.portable import (
    WORLD_FILES_KEY,
    WORLDS_DIR,
    copy_world_files,
    training_world,
)
from pulslam.training.progress import ProgressCallback, planned_timesteps
from pulslam.training.variants import check_variant, variant_config

TB_RUN_NAME = "PPO"
"""TensorBoard sub-folder prefix (``tb/PPO_1``); a resumed run keeps writing to the same one."""


@dataclass(frozen=True)
class TrainSettings:
    """The resolved settings of one run (what ``run.json`` records, besides provenance)."""

    variant: str
    world: str
    backend: str
    seed: int
    n_envs: int
    config: PulslamConfig

    def as_json(self) -> dict[str, Any]:
        """JSON form: the fields, config as a nested dict."""
        return {
            "variant": self.variant,
            "world": self.world,
            "backend": self.backend,
            "seed": self.seed,
            "n_envs": self.n_envs,
            "config": self.config.model_dump(mode="json"),
        }


@dataclass(frozen=True)
class TrainResult:
    """What :func:`train` did.

    Attributes:
        run_dir: the run folder.
        timesteps: ``num_timesteps`` of the model at the end (the last checkpoint's on Ctrl-C).
        start_timestep: ``num_timesteps`` when this call started (the checkpoint's on resume).
        episodes: episodes finished so far (rows of ``episodes.csv``).
        interrupted: training was stopped by Ctrl-C (a checkpoint was written).
        model_path: the final model, or the interrupt checkpoint.
        elapsed: wall seconds of this call's training.
        steps_per_second: env steps trained per wall second in this call.
    """

    run_dir: Path
    timesteps: int
    start_timestep: int
    episodes: int
    interrupted: bool
    model_path: Path
    elapsed: float
    steps_per_second: float


def default_n_envs() -> int:
    """Parallel environments by default: the number of CPU cores usable by this process."""
    return usable_cores()


def resume_seed(seed: int, timestep: int) -> int:
    """Seed of a run resumed at ``timestep``: new episodes, still a function of ``seed``."""
    if timestep == 0:
        return seed
    state = np.random.SeedSequence([seed, timestep]).generate_state(1)
    return int(state[0] % (2**31 - 1))


def _check_positive_int(name: str, value: int | None) -> None:
    if value is None:
        return
    if isinstance(value, bool) or int(value) != value or value < 1:
        raise InvalidArgumentError(f"{name} must be a positive integer, got {value!r}")


def _check_seed(seed: int | None) -> None:
    if seed is not None and (isinstance(seed, bool) or int(seed) != seed or seed < 0):
        raise InvalidArgumentError(f"--seed must be an integer >= 0, got {seed!r}")


def _with_timesteps(cfg: PulslamConfig, timesteps: int | None) -> PulslamConfig:
    if timesteps is None:
        return cfg
    train = cfg.train.model_copy(update={"total_timesteps": int(timesteps)})
    return cfg.model_copy(update={"train": train})


def _fresh_settings(
    variant: str | None,
    world: str | None,
    backend: str | None,
    seed: int | None,
    n_envs: int | None,
    timesteps: int | None,
    config_path: str | os.PathLike[str] | None,
    overrides: tuple[str, ...],
) -> TrainSettings:
    if variant is None:
        raise InvalidArgumentError("--variant is required (baseline, lsd or full)")
    check_variant(variant)
    cfg = _with_timesteps(variant_config(variant, config_path, overrides), timesteps)
    return TrainSettings(
        variant=variant,
        world=world or "env1",
        backend=backend or "gtsam",
        seed=0 if seed is None else int(seed),
        n_envs=default_n_envs() if n_envs is None else int(n_envs),
        config=cfg,
    )


def _recorded_rollout(config: Any) -> Any:
    """A saved run config as it ran: runs recorded before ``train.rollout`` existed were
    collected in SB3's lock-step, so they resume in it (not in today's default)."""
    if isinstance(config, dict) and isinstance(config.get("train"), dict) and (
            "rollout" not in config["train"]):
        return {**config, "train": {**config["train"], "rollout": "lockstep"}}
    return config


def _resume_settings(
    run_dir: Path,
    given: dict[str, Any],
    timesteps: int | None,
    config_path: str | os.PathLike[str] | None,
    overrides: tuple[str, ...],
) -> TrainSettings:
    saved = read_json(run_dir / RUN_FILE) if (run_dir / RUN_FILE).is_file() else None
    if saved is None:
        raise CheckpointError(
            f"--resume: {run_dir} is not a training run folder ({RUN_FILE} missing)"
        )
    for key in RESUME_FIXED:
        if key not in saved:
            raise CheckpointError(f"{run_dir / RUN_FILE}: lacks {key!r}")
        value = given.get(key)
        if value is not None and value != saved[key]:
            raise CheckpointError(
                f"--resume: --{key.replace('_', '-')} {value!r} differs from the run's "
                f"{saved[key]!r}; a run resumes with its own settings"
            )
    variant = str(saved["variant"])
    try:
        saved_cfg = PulslamConfig.model_validate(_recorded_rollout(saved.get("config", {})))
    except ValueError as err:
        raise CheckpointError(
            f"{run_dir / RUN_FILE}: config does not fit this pulslam version: "
            f"{str(err).splitlines()[0]}"
        ) from None
    if config_path is not None or overrides:
        new_cfg = variant_config(variant, config_path, overrides)
    else:
        new_cfg = saved_cfg
    new_cfg = _with_timesteps(new_cfg, timesteps)
    old = saved_cfg.model_dump(mode="json")
    new = new_cfg.model_dump(mode="json")
    for d in (old, new):
        d["train"].pop("total_timesteps", None)
    diff = config_differences(old, new)
    if diff:
        raise CheckpointError(
            f"--resume: the config differs from the run's in {', '.join(diff)}; "
            "a run resumes with its own config (only --timesteps may change)"
        )
    return TrainSettings(
        variant=variant,
        world=str(saved["world"]),
        backend=str(saved["backend"]),
        seed=int(saved["seed"]),
        n_envs=int(saved["n_envs"]),
        config=new_cfg,
    )


def _whole_rollouts(settings: TrainSettings, start: int,
                    notify: Callable[[str], None] | None) -> TrainSettings:
    """``settings`` with ``train.total_timesteps`` rounded up to the step PPO really stops at
    (whole rollouts from ``start``), saying so through ``notify`` when it changes."""
    t = settings.config.train
    rollout = t.n_steps * settings.n_envs
    planned = planned_timesteps(t.total_timesteps, start, rollout)
    if planned == t.total_timesteps:
        return settings
    if notify is not None:
        notify(f"timesteps {t.total_timesteps:,} is not a whole number of rollouts "
               f"(train.n_steps {t.n_steps} × n_envs {settings.n_envs} = {rollout:,} steps"
               f"{f' from step {start:,}' if start else ''}); training {planned:,} steps")
    return TrainSettings(settings.variant, settings.world, settings.backend, settings.seed,
                         settings.n_envs, _with_timesteps(settings.config, planned))


def _clear_run_artifacts(run_dir: Path) -> None:
    """``--force``: remove the files a previous run left (only the ones training writes)."""
    for name in (CHECKPOINT_DIR, TB_DIR, WORLDS_DIR):
        shutil.rmtree(run_dir / name, ignore_errors=True)
    for name in (RUN_FILE, CONFIG_FILE, EPISODES_FILE, FINAL_MODEL, FINAL_META, "training.png",
                 EVALUATIONS_FILE, BEST_MODEL, BEST_META):
        (run_dir / name).unlink(missing_ok=True)


def learning_rate(value: float, schedule: str) -> Any:
    """SB3's ``learning_rate`` argument for ``train.learning_rate_schedule``.

    ``"linear"`` is SB3's own :class:`~stable_baselines3.common.utils.LinearSchedule` from
    ``value`` at the start (``progress_remaining`` 1) to 0 at the end of the budget.
    """
    if schedule == "linear":
        from stable_baselines3.common.utils import LinearSchedule

        return LinearSchedule(value, 0.0, 1.0)
    if schedule == "constant":
        return value
    raise InvalidArgumentError(
        f"train.learning_rate_schedule must be 'constant' or 'linear', got {schedule!r}")


PRETRAINED_MODEL = "pretrained_model.zip"
"""The behaviour-cloned policy before PPO (``train.pretrain_steps > 0``)."""


def load_initial_weights(model: Any, path: str) -> None:
    """Load the policy (and value) weights of the SB3 zip ``path`` into ``model.policy``.

    Raises:
        CheckpointError: the file is missing, not an SB3 zip, or its network differs.
    """
    from pulslam.safezip import load_torch_member

    state = load_torch_member(Path(path), "policy.pth")
    try:
        model.policy.load_state_dict(state, strict=True)
    except (RuntimeError, TypeError) as err:
        raise CheckpointError(
            f"train.init_policy {path}: weights do not fit this run's network: "
            f"{str(err).splitlines()[0]}") from None


def build_model(settings: TrainSettings, venv: Any, run_dir: Path) -> Any:
    """A fresh SB3 PPO with the paper's network and the config's hyperparameters."""
    from stable_baselines3 import PPO

    from pulslam.policy_net import adam_kwargs, paper_policy_kwargs
    from pulslam.training.async_rollout import AsyncRolloutPPO

    t = settings.config.train
    algorithm = AsyncRolloutPPO if t.rollout == "async" else PPO
    return algorithm(
        "MultiInputPolicy",
        venv,
        learning_rate=learning_rate(t.learning_rate, t.learning_rate_schedule),
        n_steps=t.n_steps,
        batch_size=t.batch_size,
        n_epochs=t.n_epochs,
        gamma=t.gamma,
        gae_lambda=t.gae_lambda,
        clip_range=t.clip_range,
        ent_coef=t.ent_coef,
        vf_coef=t.vf_coef,
        max_grad_norm=t.max_grad_norm,
        policy_kwargs=dict(paper_policy_kwargs(t.hidden), optimizer_kwargs=adam_kwargs()),
        tensorboard_log=str(run_dir / TB_DIR),
        seed=settings.seed,
        device="cpu",
        verbose=0,
    )


def train(
    out: str | os.PathLike[str],
    variant: str | None = None,
    *,
    world: str | None = None,
    backend: str | None = None,
    timesteps: int | None = None,
    seed: int | None = None,
    n_envs: int | None = None,
    n_workers: int | None = None,
    config_path: str | os.PathLike[str] | None = None,
    overrides: list[str] | tuple[str, ...] = (),
    resume: bool = False,
    force: bool = False,
    progress_bar: bool = False,
    env_factory: EnvFactory | None = None,
    start_method: str | None = None,
    torch_threads: int | None = 1,
    progress_every: float = 30.0,
    notify: Callable[[str], None] | None = None,
) -> TrainResult:
    """Train (or resume) one variant with PPO and write the run folder ``out``.

    Args:
        out: run folder; a folder holding a run is refused unless ``force`` (which first
            removes that run's files) or ``resume``.
        variant: ``baseline`` | ``lsd`` | ``full`` (required for a new run).
        world: training world (default ``env1``).
        backend: SLAM backend of the env (default ``gtsam``).
        timesteps: total env steps (default: ``train.total_timesteps``, Table 1: 350,000).
            PPO trains whole rollouts (``train.n_steps × n_envs`` steps), so a total that is
            not a whole number of rollouts is rounded up to one, recorded as the run's
            ``train.total_timesteps`` and reported through ``notify``. On resume the total may
            be raised; training continues up to it.
        seed: seeds PyTorch, NumPy and env ``i`` (``seed + i`` at the first reset).
        n_envs: parallel environments (default: CPU cores); part of the run's settings.
        n_workers: processes stepping them (default: one per env, at most the CPU cores).
            Fewer workers than envs step blocks of envs in turn: same rollouts, less waiting
            (:mod:`pulslam.training.worker_pool`). Not a run setting: resume may change it.
        config_path, overrides: YAML file and ``key=value`` overrides over the variant preset.
        resume: continue from ``out``'s newest checkpoint. Omitted settings come from the run;
            given ones must equal it.
        progress_bar: report progress on stdout: a bar on a terminal, else a plain line
            every ``progress_every`` seconds (steps, steps/s, ETA, mean coverage) and at the
            end (:mod:`pulslam.training.progress`).
        env_factory: environment class with ``ExplorationEnv``'s signature (default
            :class:`pulslam.env.ExplorationEnv`).
        start_method: multiprocessing start method of ``SubprocVecEnv`` (SB3 default).
        torch_threads: ``torch.set_num_threads`` for this process (default 1: the 64×64 MLP
            gains nothing from intra-op threads, and the env workers need the cores);
            ``None`` leaves PyTorch's setting alone.
        progress_every: seconds between plain progress lines (output not a terminal).
        notify: receives one-line notices (a rounded ``timesteps``); default: none shown.

    A world given as a file is copied into the run folder (:mod:`pulslam.training.portable`),
    so a run resumes from any directory.

    Returns:
        :class:`TrainResult`. On Ctrl-C the steps taken so far are trained on (a short last
        rollout), a checkpoint is written at that step and ``interrupted`` is set.

    Raises:
        UnknownNameError: unknown variant. ConfigError: bad config key or value.
        InvalidArgumentError: non-positive ``timesteps`` / ``n_envs``, negative ``seed``.
        CheckpointError: ``resume`` without a checkpoint or with different settings.
        ResultsError: ``out`` holds a run and neither ``force`` nor ``resume`` is given.
    """
    import torch
    from stable_baselines3.common.callbacks import CallbackList

    _check_positive_int("--timesteps", timesteps)
    _check_positive_int("--n-envs", n_envs)
    _check_seed(seed)
    if variant is not None:
        check_variant(variant)
    run_dir = Path(out)
    overrides = tuple(overrides)

    ckpt_path: Path | None = None
    start_timestep = 0
    if resume:
        if not run_dir.is_dir():
            raise CheckpointError(f"--resume: {run_dir} does not exist")
        given = {"variant": variant, "world": world, "backend": backend, "seed": seed,
                 "n_envs": n_envs}
        settings = _resume_settings(run_dir, given, timesteps, config_path, overrides)
        try:  # weights only, no unpickling; a truncated newest falls back to the previous
            ckpt_path, ckpt_meta, ckpt_weights = usable_checkpoint(run_dir)
        except CheckpointError as err:
            raise CheckpointError(f"--resume: {err}; start a new run without --resume") from None
        start_timestep = int(ckpt_meta["timestep"])
        total = settings.config.train.total_timesteps
        if total <= start_timestep:
            raise InvalidArgumentError(
                f"--resume: the run is already at {start_timestep} of {total} timesteps; "
                "pass a larger --timesteps to train further"
            )
    else:
        settings = _fresh_settings(variant, world, backend, seed, n_envs, timesteps,
                                   config_path, overrides)
        if check_output_folder(run_dir, "train", force, (RUN_FILE,)) and not force:
            raise ResultsError(f"{run_dir}: already holds a training run; resume it or pass "
                               "force=True (--force) to replace it")

    if n_workers is not None:
        check_n_workers(n_workers, settings.n_envs)
    notices: list[str] = []  # said once the world and backend are known to be good
    settings = _whole_rollouts(settings, start_timestep, notices.append)
    env_world = training_world(read_json(run_dir / RUN_FILE), run_dir) if resume else None
    spec = EnvSpec(world=env_world or settings.world, backend=settings.backend,
                   config=settings.config, factory=env_factory)
    # Build one env here first: a bad world or backend name is then a clear error raised in
    # this process (not a crashed worker), before anything is written to the run folder.
    build_env(spec).close()
    if notify is not None:
        for line in notices:
            notify(line)
    lock = FolderLock(run_dir)
    lock.acquire()  # a second process training into this folder is refused, naming this one
    if not resume:
        claim_output_folder(run_dir, "train")
        if force:
            _clear_run_artifacts(run_dir)

    if torch_threads is not None:
        _check_positive_int("torch_threads", torch_threads)
        torch.set_num_threads(int(torch_threads))
    provenance = {"git_revision": git_revision(), "versions": package_versions()}
    run_info = dict(settings.as_json(), **provenance)
    if not resume:
        run_info[WORLD_FILES_KEY] = copy_world_files(settings.world, run_dir)
        spec = EnvSpec(world=training_world(run_info, run_dir), backend=settings.backend,
                       config=settings.config, factory=env_factory)
        write_json(run_dir / RUN_FILE, dict(run_info, created=now_utc()))
    else:
        # Record the resume (and a raised budget) in run.json; keep what the run started with.
        saved = read_json(run_dir / RUN_FILE)
        resumes = [*saved.get("resumes", []),
                   {"timestep": start_timestep, "time": now_utc(),
                    "total_timesteps": settings.config.train.total_timesteps,
                    "git_revision": provenance["git_revision"]}]
        saved["config"] = run_info["config"]
        if WORLD_FILES_KEY in saved:
            run_info[WORLD_FILES_KEY] = saved[WORLD_FILES_KEY]
        resumed_run = dict(saved, resumes=resumes)  # written once the weights are restored
    write_text(run_dir / CONFIG_FILE,
               yaml.safe_dump(settings.config.model_dump(mode="json"), sort_keys=False))

    writer = EpisodeWriter(run_dir / EPISODES_FILE)
    writer.start(resume_timestep=start_timestep if resume else None)
    flag = StopFlag()
    venv = StopBeforeStep(make_vec_env(spec, settings.n_envs, start_method=start_method,
                                       n_workers=n_workers,
                                       rollout=settings.config.train.rollout), flag)
    stopped = False
    progress: ProgressCallback | None = None
    try:
        if ckpt_path is not None:
            model = build_model(settings, venv, run_dir)
            restore_checkpoint(model, ckpt_weights, ckpt_meta)
            model.set_random_seed(resume_seed(settings.seed, start_timestep))
            write_json(run_dir / RUN_FILE, resumed_run)
        else:
            model = build_model(settings, venv, run_dir)
            if settings.config.train.init_policy is not None:
                load_initial_weights(model, settings.config.train.init_policy)
                run_info["init_policy"] = {
                    "path": settings.config.train.init_policy,
                    "sha256": file_digest(settings.config.train.init_policy)}
                saved = read_json(run_dir / RUN_FILE)
                write_json(run_dir / RUN_FILE, dict(saved, init_policy=run_info["init_policy"]))
            elif settings.config.train.pretrain_steps > 0:
                from pulslam.training.pretrain import pretrain_policy

                teacher_env = build_env(spec)
                summary = pretrain_policy(model, teacher_env.unwrapped, settings.config,
                                          settings.seed,
                                          log=lambda line: print(line, file=sys.stderr,
                                                                 flush=True))
                teacher_env.close()
                model.save(run_dir / PRETRAINED_MODEL)  # the warm start alone, for comparison
                run_info["pretrain"] = summary
                saved = read_json(run_dir / RUN_FILE)
                write_json(run_dir / RUN_FILE, dict(saved, pretrain=summary))

        def checkpoint_info() -> dict[str, Any]:
            return dict(run_info, episodes=writer.episodes)

        ckpt_cb = CheckpointCallback(run_dir, settings.config.train.checkpoint_every,
                                     settings.config.train.keep_checkpoints, checkpoint_info, flag)
        callback_list: list[Any] = [EpisodeCsvCallback(writer, settings.variant, settings.seed),
                                    ckpt_cb]
        train_cfg = settings.config.train
        if train_cfg.eval_every > 0:
            callback_list.append(GreedyEvalCallback(
                run_dir, lambda: build_eval_env(spec), train_cfg.eval_every,
                train_cfg.eval_episodes, train_cfg.eval_max_steps, checkpoint_info,
            ))
        if train_cfg.ent_coef_schedule == "linear":
            callback_list.append(EntropyScheduleCallback(
                train_cfg.ent_coef, train_cfg.ent_coef_final, train_cfg.total_timesteps))
        total = settings.config.train.total_timesteps
        if progress_bar:
            progress = ProgressCallback(total, every=progress_every)
            callback_list.append(progress)
        callbacks = CallbackList(callback_list)
        began = time.perf_counter()
        with sigint_requests_stop(flag):
            try:
                model.learn(
                    total_timesteps=total - start_timestep,
                    callback=callbacks,
                    reset_num_timesteps=not resume,
                    tb_log_name=TB_RUN_NAME,
                )
            except StopRequested:  # Ctrl-C: train on the steps taken, then save at them
                stopped = True
                callbacks.on_rollout_end()
                train_partial_rollout(model)
        if progress is not None:
            progress.close()
        elapsed = time.perf_counter() - began
        trained = int(model.num_timesteps) - start_timestep
        timesteps_done = int(model.num_timesteps)
        if stopped:
            model_path = ckpt_cb.save()
        else:
            ckpt_cb.save()
            final_info = dict(checkpoint_info(), train_seconds=elapsed,
                              steps_per_second=trained / elapsed if elapsed > 0 else 0.0)
            model_path = save_final(model, run_dir, final_info)
    finally:
        writer.close()
        venv.close()
        lock.release()
    return TrainResult(
        run_dir=run_dir,
        timesteps=timesteps_done,
        start_timestep=start_timestep,
        episodes=writer.episodes,
        interrupted=stopped,
        model_path=model_path,
        elapsed=elapsed,
        steps_per_second=trained / elapsed if elapsed > 0 else 0.0,
    )
