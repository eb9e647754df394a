"""``python -m mscvp_lit [overrides]``: the Hydra app's entry, and its exit policy.

Exit status: 0 done; 2 a configuration, data or checkpoint error the user can fix (one paragraph, no
traceback); 1 an unexpected error (traceback) or a sweep with a failed job; 130 / 143 Ctrl-C / SIGTERM
(after the checkpoint is written). In a sweep one failed job is recorded and the sweep goes on.
"""

from __future__ import annotations

import os
import sys
import traceback
from pathlib import Path

import hydra
from hydra.errors import HydraException
from omegaconf import DictConfig
from omegaconf.errors import OmegaConfBaseException

from mscvp_lit.app.context import is_multirun, skip_done
from mscvp_lit.app.interrupts import InterruptWatch
from mscvp_lit.app.logs import note_log_sizes, quiet_libraries
from mscvp_lit.app.messages import (
    check_launcher,
    check_override_syntax,
    describe_compose_error,
    describe_os_error,
    interrupt_message,
    user_message,
)
from mscvp_lit.app.record import Progress, stored_objective, write_failure
from mscvp_lit.app.run import run
from mscvp_lit.app.run_guards import run_dir_was_made, run_status
from mscvp_lit.config.compose import config_dir
from mscvp_lit.errors import CheckpointError, ConfigError, DataFormatError, NonFiniteLossError

# Ctrl-C / SIGTERM: said at once, acted on where the run can save (installed by main())
WATCH = InterruptWatch()


def close_wandb() -> None:
    if "wandb" in sys.modules:
        import wandb

        if wandb.run is not None:
            wandb.finish()


def interrupted(progress: Progress) -> bool:
    return bool(getattr(progress.trainer, "interrupted", False))


@hydra.main(version_base="1.3", config_path=str(config_dir()), config_name="main")
def _app(cfg: DictConfig) -> float | None:
    """The Hydra task; returns the final test (or val) MAE for Hydra sweepers."""
    quiet_libraries()
    note_log_sizes()
    output_dir = Path(cfg.paths.output_dir)
    if skip_done(cfg) and run_status(output_dir) == "ok":
        print(f"mscvp_lit: {output_dir} is done (metrics.json: ok): skipped (sweep.skip_done=true)")
        return stored_objective(output_dir)
    progress = Progress(dir_was_made=run_dir_was_made())
    WATCH.follow(progress.position)
    try:
        payload = run(cfg, progress)
    except (KeyboardInterrupt, SystemExit) as err:
        # Lightning turns Ctrl-C during fit/test into sys.exit(1) after its on_exception hooks
        if isinstance(err, SystemExit) and not interrupted(progress):
            raise
        reason = WATCH.stop_reason()
        stopped = "terminated (SIGTERM)" if reason == "SIGTERM" else "interrupted (Ctrl-C)"
        write_failure(cfg, KeyboardInterrupt(stopped), progress)
        close_wandb()
        print(interrupt_message(cfg, progress, stopped.split(" ")[0]), file=sys.stderr)
        raise SystemExit(WATCH.exit_status()) from None
    except (ConfigError, DataFormatError, CheckpointError, NonFiniteLossError) as err:
        write_failure(cfg, err, progress)
        close_wandb()
        print(user_message(err, progress.exception_checkpoint()), file=sys.stderr)
        if is_multirun():
            return None
        raise SystemExit(2) from None
    except Exception as err:
        write_failure(cfg, err, progress)
        close_wandb()
        if is_multirun():  # one failed job must not stop the sweep; it is recorded as failed
            traceback.print_exc()
            return None
        raise
    close_wandb()
    return payload["metrics"].get("test/mae", payload["metrics"].get("val/mae"))


def main() -> None:
    """``python -m mscvp_lit``: the Hydra app. A configuration Hydra cannot compose stops it with one
    paragraph and exit status 2, like every other configuration or data error (``HYDRA_FULL_ERROR=1``
    shows Hydra's own report instead)."""
    WATCH.install()
    user_full_error = "HYDRA_FULL_ERROR" in os.environ
    if not user_full_error:
        os.environ["HYDRA_FULL_ERROR"] = "1"  # composition errors then reach this function
    from mscvp_lit.app.sweep_report import last_sweep_failed

    launcher_problem = check_launcher(sys.argv[1:]) or check_override_syntax(sys.argv[1:])
    if launcher_problem is not None:
        print(f"mscvp_lit: error: {launcher_problem}", file=sys.stderr)
        raise SystemExit(2)
    try:
        _app()
    except (HydraException, OmegaConfBaseException) as err:
        if user_full_error:
            raise
        print(f"mscvp_lit: error: {describe_compose_error(err)}", file=sys.stderr)
        raise SystemExit(2) from None
    except OSError as err:  # Hydra creating the run dir, or writing its .hydra/ files
        if user_full_error:
            raise
        print(f"mscvp_lit: error: {describe_os_error(err)}", file=sys.stderr)
        raise SystemExit(2) from None
    except Exception:
        if user_full_error:
            raise
        traceback.print_exc()
        raise SystemExit(1) from None
    finally:
        if not user_full_error:
            os.environ.pop("HYDRA_FULL_ERROR", None)
    if last_sweep_failed():
        raise SystemExit(1)


if __name__ == "__main__":
    main()
