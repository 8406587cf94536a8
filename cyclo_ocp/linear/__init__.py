"""Linear design about a trim: trim NLP, linearisation, modal and reachability analysis, LQR,
CP thrust allocation and the LQR flown in closed loop on the nonlinear model."""
