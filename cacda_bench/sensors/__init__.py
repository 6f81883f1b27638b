"""Sensors: the UST-05LX LiDAR ring, positioning noise, nearest-neighbour communication."""
