"""What every command of the ``hapteleop`` CLI shares, on both sides: option types and file
checks (:mod:`.arguments`), the simulator's options (:mod:`.simulator_options`), a progress
bar (:mod:`.progress`)."""
