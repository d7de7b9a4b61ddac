"""Writing test tlogs: a clock a TlogWriter can stamp records with, set by hand."""


class TlogClock:
    """``t`` seconds after a fixed epoch; the test advances ``t``."""

    t = 0.0

    def monotonic_s(self):
        return self.t

    def epoch_us(self):
        return 1_700_000_000_000_000 + int(self.t * 1e6)
