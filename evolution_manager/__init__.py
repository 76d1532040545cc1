"""NEAT evolution engine (pure Python, no ROS): config, innovations, mutation,
crossover, speciation, reproduction, population, evaluators, checkpoints, stats."""

from evolution_manager.evaluators import (EvalResult, Evaluator, ProcessPoolEvaluator,
                                          SerialEvaluator)
from evolution_manager.neat_config import NeatConfig, load_neat_config
from evolution_manager.population import Population

__all__ = ["EvalResult", "Evaluator", "NeatConfig", "Population", "ProcessPoolEvaluator",
           "SerialEvaluator", "load_neat_config"]
