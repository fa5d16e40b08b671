"""Test helper: whether a process has ended, read from /proc (Linux)."""


def gone(pid: int) -> bool:
    """Whether process ``pid`` has ended (a zombie that no one reaped yet has)."""
    try:
        with open(f"/proc/{pid}/status") as fh:
            return any(line.startswith("State:") and "Z" in line for line in fh)
    except FileNotFoundError:
        return True
