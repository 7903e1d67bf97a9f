"""Using a trained model: describe scans, build a database of places, localise new scans."""

from clpr.place.database import Match, PlaceDatabase
from clpr.place.recognizer import PlaceRecognizer
from clpr.place.scans import load_scan

__all__ = ["Match", "PlaceDatabase", "PlaceRecognizer", "load_scan"]
