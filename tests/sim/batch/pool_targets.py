"""Module-level functions for the pool tests (spawned workers import them by name)."""

from __future__ import annotations

import os
import signal
import time

STATE: dict[str, int] = {}


def remember_init(arg: int) -> None:
    STATE["init_pid"] = os.getpid()
    STATE["arg"] = arg


def square(x: int) -> tuple[int, int, int | None, int | None]:
    """x squared, and who computed it after which initializer."""
    return x * x, os.getpid(), STATE.get("init_pid"), STATE.get("arg")


def noisy_square(x: int) -> tuple[int, int, int | None, int | None]:
    print("worker chatter on stdout")  # must not reach the parent's stdout
    return square(x)


def fail_on_three(x: int) -> int:
    if x == 3:
        raise ValueError("three is not allowed")
    return x


def die_on_two(x: int) -> int:
    if x == 2:
        os.kill(os.getpid(), signal.SIGKILL)
    return x


def nap(x: int) -> int:
    time.sleep(30)
    return x


def spin(x: int) -> int:
    """Burn about 20 ms of CPU (the pool's statistics must see it in the workers)."""
    end = time.process_time() + 0.02
    while time.process_time() < end:
        pass
    return x
