"""The experiment machinery: the evaluation protocol, the one launcher of build/train, trained
runs, the sway report, fits, sweeps and the Ray cluster."""
