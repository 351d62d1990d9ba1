"""Subprocess helpers for the trial-store tests: an ask/tell loop, a racing teller, a tell/amend/retract churn."""

import random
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
    elif mode == "churn":
        # tell, amend and retract in a loop (seeded), printing an acknowledgement after each commit;
        # the parent kills this process with SIGKILL at a random moment and checks every ack is kept
        import pandas  # noqa: F401  (imported before the loop: the kill should land in the loop, not in an import)

        rng = random.Random(int(sys.argv[3]))
        while True:
            with TrialStore(path) as st:
                a = st.ask()
                if a is None:
                    print("finished", flush=True)
                    break
                v = objective(a.params)
                st.tell(v, ask_id=a.id, notes="churn")
                print(f"tell {a.id} {v!r}", flush=True)
                told = [int(t) for t, s in zip(st.history()["trial"], st.history()["status"]) if s == "success"]
                if told and rng.random() < 0.3:
                    k = rng.choice(told)
                    w = objective(st.history().set_index("trial").loc[k, ["a", "b"]].to_dict()) * 1.01
                    st.amend(k, w, reason="churn")
                    print(f"amend {k} {w!r}", flush=True)
                elif told and rng.random() < 0.1:
                    k = rng.choice(told)
                    st.retract(k, reason="churn")
                    print(f"retract {k}", flush=True)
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
