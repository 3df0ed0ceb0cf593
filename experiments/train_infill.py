"""Train the diffusion infiller's two models (body denoiser, root regressor) on the Bandai dataset.

    python experiments/train_infill.py [--steps 12000] [--out cache/infill] [--export-only]

A thin main over `meojax.infill.trainer` (also `meojax train`): see it for resuming, the
checkpoint, the curves and the export into the package.
"""

import argparse

from meojax.infill.trainer import add_arguments, config_from_args, run

if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(ap)
    run(config_from_args(ap.parse_args()))
