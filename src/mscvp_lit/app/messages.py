"""Errors translated for the user: one paragraph or line each, naming what is wrong and the fix (Hydra's
composition errors, unknown keys, misread overrides, launchers, file-system errors, interrupts)."""

from __future__ import annotations

import difflib
import re
import shutil
from pathlib import Path

from hydra.errors import MissingConfigException
from omegaconf import DictConfig

from mscvp_lit.app.context import task_overrides
from mscvp_lit.app.record import Progress
from mscvp_lit.app.run_guards import command_line


def user_message(err: BaseException, saved: Path | None = None) -> str:
    """One paragraph for an error the user can fix: what is wrong, where, and how to fix it."""
    message = str(err).rstrip(".")
    hint = getattr(err, "hint", None)
    if hint:
        message += f". To fix: {hint}"
    if saved is not None:
        message += f". The progress so far is saved: resume with ckpt_path={saved}"
    return f"mscvp_lit: error: {message}."


_DETAIL_PREFIXES = ("full_key:", "object_type=", "reference_type=", "Set the environment variable")


def describe_unknown_key(err: BaseException) -> str | None:
    """``trainer.max_epoch=3``: the closest key of the composed node and the override that sets it
    (Hydra's own advice, ``+trainer.max_epoch=3``, adds a key that the component then refuses)."""
    cause = err.__cause__
    parent = getattr(cause, "parent_node", None)
    key, full_key = getattr(cause, "key", None), getattr(cause, "full_key", None)
    given = re.search(r"Could not override '([^']+)'.*?use \+\1=(.*)$", str(err), re.S)
    if not isinstance(parent, DictConfig) or key is None or not full_key or given is None:
        return None
    override, value = given.group(1), given.group(2).strip()
    depth = len(re.sub(r"\[(\d+)\]", r".\1", str(full_key)).split(".")) - 1  # levels[0] -> levels.0
    parts = override.split(".")
    prefix, rest = ".".join(parts[:depth]), parts[depth + 1 :]
    keys = sorted(str(k) for k in parent)
    where = prefix or "the top level"
    close = difflib.get_close_matches(str(key), keys, n=1)
    if close:
        fixed = ".".join([*parts[:depth], close[0], *rest])
        return f"{override}={value}: {where} has no key '{key}'; did you mean {fixed}={value}?"
    nested = _nested_key(parent, str(key))
    if nested and not rest:
        fixed = ".".join([*parts[:depth], nested])
        return f"{override}={value}: {where} has no key '{key}'; did you mean {fixed}={value}?"
    shown = ", ".join(keys[:25]) + (", ..." if len(keys) > 25 else "")
    return f"{override}={value}: {where} has no key '{key}'; its keys: {shown}"


def _nested_key(parent: DictConfig, key: str) -> str | None:
    """``child.key`` for a key one level down in ``parent`` (the same name, else the closest one:
    ``write_previews`` -> ``view_files.previews``), or None. Values are not resolved (an interpolation
    may need the Hydra runtime, which is not set while an override is refused)."""
    names = {
        f"{child!s}.{name!s}": str(name)
        for child, node in parent.items_ex(resolve=False)
        if isinstance(node, DictConfig)
        for name in node
    }
    same = [path for path, name in names.items() if name == key]
    if same:
        return same[0]
    close = difflib.get_close_matches(key, list(names.values()), n=1)
    return next((path for path, name in names.items() if close and name == close[0]), None)


def describe_compose_error(err: BaseException) -> str:
    """One line for a configuration Hydra could not compose (unknown option, wrong type, bad key)."""
    if isinstance(err, MissingConfigException) and err.missing_cfg_file and err.options:
        group, _, name = str(err.missing_cfg_file).rpartition("/")
        if group:
            options = sorted(str(o) for o in err.options)
            close = difflib.get_close_matches(name, options, n=1)
            guess = f" (did you mean {group}={close[0]}?)" if close else ""
            return f"unknown {group} '{name}'{guess}; choose one of: {', '.join(options)}"
    unknown = describe_unknown_key(err)
    if unknown is not None:
        return unknown
    lines = []
    for part in (err, err.__cause__):
        if part is None:
            continue
        for line in str(part).splitlines():
            line = line.strip().rstrip(".")
            if line and not line.startswith(_DETAIL_PREFIXES) and line not in lines:
                lines.append(line)
    if lines and lines[0].startswith("Error merging override "):
        lines[0] = lines[0].removeprefix("Error merging override ") + ":"
        return " ".join(lines)
    return "; ".join(lines) or type(err).__name__


def check_launcher(argv: list[str]) -> str | None:
    """``hydra/launcher=slurm`` on a machine without SLURM: what to do instead (None when fine)."""
    chosen = [a.split("=", 1)[1] for a in argv if a.startswith("hydra/launcher=")]
    if not chosen or "slurm" not in chosen[-1] or shutil.which("sbatch") or shutil.which("srun"):
        return None
    return (
        f"hydra/launcher={chosen[-1]} submits the jobs to SLURM, but sbatch/srun are not on this machine's "
        "PATH: run the command on the cluster's login node, or use hydra/launcher=local (parallel jobs "
        "here) or no launcher (one job after another)"
    )


# Hydra's own command-line flags (python -m mscvp_lit --help lists them)
_HYDRA_FLAGS = (
    "--help", "-h", "--hydra-help", "--version", "--cfg", "-c", "--resolve", "--package", "-p", "--run",
    "-r", "--multirun", "-m", "--shell-completion", "-sc", "--config-path", "-cp", "--config-name", "-cn",
    "--config-dir", "-cd", "--experimental-rerun", "--info", "-i",
)  # fmt: skip


def check_override_syntax(argv: list[str]) -> str | None:
    """Overrides Hydra would misread, with the form to use (None when all are fine): a leading ``--``
    (``--data=blendedmvs``) and a ``~`` the shell did not expand (``data.root=~/x``)."""
    for arg in argv:
        name = arg.split("=", 1)[0]
        if arg.startswith("-") and name not in _HYDRA_FLAGS and "=" in arg:
            plain = arg.lstrip("-")
            return f"{arg}: overrides take no leading dashes: {plain}"
        if "=" in arg and not arg.startswith("-") and arg.split("=", 1)[1].startswith("~"):
            value = arg.split("=", 1)[1]
            return (
                f"{arg}: the shell expands ~ only at the start of a word, so {value} reached the app as it "
                f"is: use {name}=$HOME{value[1:]} or an absolute path"
            )
    return None


def describe_os_error(err: OSError) -> str:
    """One line for a file the app could not create or open: which, why, and the usual fix."""
    where = f" {err.filename}" if err.filename else ""
    return (
        f"cannot use{where} ({err.strerror or err}); when it is the run's output folder, choose a writable "
        "one: hydra.run.dir=DIR (hydra.sweep.dir=DIR with -m)"
    )


def interrupt_message(cfg: DictConfig, progress: Progress, stopped: str = "interrupted") -> str:
    """One line for Ctrl-C / SIGTERM: the checkpoint written and the exact command that resumes from it
    (for a sweep job: into its own job dir, without ``-m``)."""
    saved = progress.exception_checkpoint()
    step = getattr(progress.trainer, "global_step", None)
    where = f" at step {step}" if step is not None else ""
    if saved is None:
        return f"mscvp_lit: {stopped}{where}; no checkpoint was written (training had not started)."
    kept = [o for o in task_overrides() if not o.startswith(("ckpt_path=", "overwrite="))]
    resume = command_line([*kept, f"ckpt_path={saved}", f"hydra.run.dir={cfg.paths.output_dir}"])
    return f"mscvp_lit: {stopped}{where}; checkpoint written: {saved}; resume with: {resume}"
