"""The world (bounds, obstacles, start, goal) and the policies' ice-cream hypercone domains (paper
Sec. IV-B)."""
