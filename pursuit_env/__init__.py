"""pursuit_env: a PettingZoo pursuit-evasion environment on polygonal city maps."""

from pursuit_env.city import City, CityError, bundled_cities, load_city

__all__ = ["City", "CityError", "bundled_cities", "load_city"]
