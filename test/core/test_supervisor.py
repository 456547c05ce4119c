"""The safe mode: a run-away learner is replaced by pass-through, reset, and re-engaged."""

from hysteresis_control.core.supervisor import SupervisedCompensator


class RunsAway:
    """A learner that reports divergence after ``after`` learning steps, and counts resets."""

    def __init__(self, after):
        self.after, self.resets = after, 0
        self.reset()

    def reset(self):
        self.n, self.resets = 0, self.resets + 1

    def step(self, w):
        return 100.0 * w

    def learn(self, v, u=None):
        self.n += 1

    @property
    def diverged(self):
        return self.n >= self.after

    def diagnostics(self):
        return {"diverged": self.diverged}

    def state_dict(self):
        return {"n": self.n}

    def load_state_dict(self, s):
        self.n = s["n"]


def test_falls_back_to_pass_through_for_the_holdoff_then_relearns():
    inner = RunsAway(after=3)
    comp = SupervisedCompensator(inner, holdoff_steps=5, fallback_gain=0.5)
    outputs = []
    for _ in range(12):
        outputs.append(comp.step(1.0))
        comp.learn(1.0)
    # 3 steps of the learner, 5 of scaled pass-through (u = 0.5 w), then the reset learner again
    assert outputs == [100.0] * 3 + [0.5] * 5 + [100.0] * 3 + [0.5]
    assert comp.fallbacks == 2 and inner.resets >= 3
    assert comp.diagnostics()["fallback"] is True
