"""Task programs: the LEGO action graph that turns a task into waypoints."""
