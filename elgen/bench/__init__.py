"""The benchmarks (``make bench``, ``python -m elgen.bench``): the speed of the compiled simulator against its
aims (DESIGN.md §3). suite (the measurements and the table), fleet (mixed fleets against homogeneous ones),
roofline (Simulation 2 against the hand-written C program sim2_hand.c), graphs (the random sensing graphs).
They use elgen as a user does, through its public API, so they sit at the top of the layers
(docs/architecture.md); nothing in elgen imports them."""
