"""Status confusion between an analytic map and the exact model, for the accuracy benchmarks.

A map that calls a stride failed where the exact model completes it (a false alarm) or
completes one the exact model fails (a miss) is wrong in a way its error statistics, taken
only where both complete, cannot show. Both counts are printed and written to the JSON.
"""

from __future__ import annotations

import collections

import numpy as np


def confusion(exact_status, map_status) -> dict:
    """Counts of (exact, map) status pairs, summarised.

    Returns ``both_ok``, ``map_fails_exact_ok`` (false alarms: a dict of the
    map's status -> count), ``map_ok_exact_fails`` (misses: the exact status ->
    count), ``both_fail_same`` / ``both_fail_other`` (both fail, with the same
    or another status), ``n`` and the two rates in percent of ``n``.
    """
    exact_status = np.asarray(exact_status, dtype=object)
    map_status = np.asarray(map_status, dtype=object)
    ex_ok, mp_ok = exact_status == "ok", map_status == "ok"
    alarms = collections.Counter(map_status[ex_ok & ~mp_ok].tolist())
    misses = collections.Counter(exact_status[~ex_ok & mp_ok].tolist())
    both_fail = ~ex_ok & ~mp_ok
    n = int(exact_status.size)
    return {
        "n": n,
        "both_ok": int((ex_ok & mp_ok).sum()),
        "map_fails_exact_ok": dict(alarms),
        "map_ok_exact_fails": dict(misses),
        "both_fail_same": int((both_fail & (exact_status == map_status)).sum()),
        "both_fail_other": int((both_fail & (exact_status != map_status)).sum()),
        "false_alarm_pct": 100.0 * sum(alarms.values()) / max(n, 1),
        "miss_pct": 100.0 * sum(misses.values()) / max(n, 1),
    }


def print_confusion(tables: dict) -> None:
    """One line per map: both ok, false alarms, misses, both failed (same / other status)."""
    print(
        f"\n{'status vs exact':<16}{'both ok':>9}{'map fails, exact ok':>26}"
        f"{'map ok, exact fails':>26}{'both fail (same/other)':>25}"
    )
    for name, t in tables.items():
        fa, mi = sum(t["map_fails_exact_ok"].values()), sum(t["map_ok_exact_fails"].values())
        print(
            f"{name:<16}{t['both_ok']:>9}{fa:>14} ({t['false_alarm_pct']:5.2f} %)"
            f"{mi:>16} ({t['miss_pct']:5.2f} %)"
            f"{t['both_fail_same']:>15} / {t['both_fail_other']}"
        )
        for label, key in (
            ("false alarms", "map_fails_exact_ok"),
            ("misses", "map_ok_exact_fails"),
        ):
            if t[key]:
                detail = ", ".join(f"{s} {c}" for s, c in sorted(t[key].items()))
                print(f"{'':<16}{label}: {detail}")
