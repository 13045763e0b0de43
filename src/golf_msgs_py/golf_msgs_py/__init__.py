"""Wire contract of the golf swing tracking suite."""
