"""Warehouse maps: the `Grid` type, the shipped map files and their manifest, and the loaders
for MovingAI `.map`/`.scen` and ROS map_server `.yaml` + `.pgm`."""

from worlds.catalog import World, list_worlds, load_world, world_names
from worlds.errors import MapFormatError, UnknownWorld
from worlds.grid import Grid
from worlds.movingai import Scenario, load_movingai_map, load_scenarios
from worlds.rosmap import load_ros_map

__all__ = [
    "Grid",
    "MapFormatError",
    "Scenario",
    "UnknownWorld",
    "World",
    "list_worlds",
    "load_movingai_map",
    "load_ros_map",
    "load_scenarios",
    "load_world",
    "world_names",
]
