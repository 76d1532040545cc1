"""NEAT genome and phenotype (pure Python, no ROS): genes, JSON, networks, controller."""

from neat_brain.controller import BrainController, OutputMap
from neat_brain.genome import (ConnectionGene, Genome, GenomeFormatError, NodeGene,
                               genome_from_dict, genome_to_dict, load_genome, save_genome)
from neat_brain.network import FeedForwardNetwork, RecurrentNetwork, steepened_sigmoid

__all__ = ["BrainController", "ConnectionGene", "FeedForwardNetwork", "Genome",
           "GenomeFormatError", "NodeGene", "OutputMap", "RecurrentNetwork",
           "genome_from_dict", "genome_to_dict", "load_genome", "save_genome",
           "steepened_sigmoid"]
