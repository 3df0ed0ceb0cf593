"""The infill's typed configs (`meojax.infill.config`): JAX-free, and a training run's defaults
are the model's and the train step's own."""

import argparse
import dataclasses
import subprocess
import sys

from meojax.infill.config import ModelConfig, RunConfig, TrainConfig, add_arguments, config_from_args


def test_the_configs_and_the_train_options_load_without_jax():
    code = ("import sys, argparse\nfrom meojax.infill.config import ModelConfig, RunConfig, TrainConfig, add_arguments\n"
            "add_arguments(argparse.ArgumentParser()); RunConfig(); TrainConfig()\n"
            "print([m for m in ('jax', 'flax', 'optax') if m in sys.modules])")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.stdout.strip() == "[]", done.stderr


def test_a_runs_defaults_are_the_train_steps_and_the_models():
    run, train, model = RunConfig(), TrainConfig(), ModelConfig()
    assert run.steps == train.total_steps
    for name in ("batch_size", "learning_rate", "warmup_steps", "velocity_weight", "acceleration_weight", "gap_prob",
                 "position_weight", "foot_weight"):
        assert getattr(run, name) == getattr(train, name), name
    assert (run.body_width, run.body_depth, run.body_precondition, run.root_width) == (model.width, model.depth, model.precondition, model.width)


def test_a_models_default_shape_is_the_feature_layouts():
    from meojax.infill.features import FEATURE_DIM, WINDOW

    assert (ModelConfig().feature_dim, ModelConfig().window) == (FEATURE_DIM, WINDOW)
    assert ModelConfig(feature_dim=7) == ModelConfig(**{**dataclasses.asdict(ModelConfig()), "feature_dim": 7})


def test_the_command_lines_defaults_are_the_runs():
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    assert config_from_args(parser.parse_args([])) == RunConfig()
    assert config_from_args(parser.parse_args(["--batch-size", "8", "--body-precondition"])) == RunConfig(batch_size=8, body_precondition=True)
