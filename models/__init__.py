"""MJCF models of the field, goal, ball and robots; shipped as package data."""
