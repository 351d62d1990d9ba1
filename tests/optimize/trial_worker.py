"""Subprocess helpers for the trial-store tests: an ask/tell loop and a racing teller."""

import sys
import time

from aquarom.errors import StoreError
from aquarom.optimize import TrialStore


def objective(p):
    return -((p["a"] - 1.0) ** 2 + 3 * (p["b"] + 2.0) ** 2)


if __name__ == "__main__":
    mode, path = sys.argv[1], sys.argv[2]
    if mode == "loop":
        # one process per trial step, as a user at the pool would do (open, ask, tell, close)
        n = int(sys.argv[3])
        for _ in range(n):
            with TrialStore(path) as st:
                a = st.ask()
                if a is None:
                    break
                time.sleep(0.01)
                st.tell(objective(a.params), ask_id=a.id, notes="loop")
    elif mode == "tell":
        start = float(sys.argv[4])
        while time.time() < start:
            pass
        with TrialStore(path) as st:
            try:
                st.tell(float(sys.argv[3]), ask_id=1)
                print("ok")
            except StoreError as e:
                print("refused:", e)
