"""The closed loop: one skeleton (:mod:`.loop`), two backends that compute the same step
(:mod:`.numpy_step`, the readable reference, and :mod:`.compiled`), events and the result."""
