"""The muscle-driven 2D biped in PyBullet (pure Python core, no ROS import here).

    from biped_sim.config import SimConfig, EpisodeConfig, InputsConfig
    from biped_sim.model import SkeletonModel, load_model
    from biped_sim.episode import EpisodeRunner, Observation, EpisodeResult

``biped_sim.node`` is the ROS wrapper; import it only where rclpy is available.
"""
