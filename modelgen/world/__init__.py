"""The simulated world: roads and obstacles, wheels on the road, the truth simulator, sensors,
measurements, and named scenarios that put them together reproducibly."""
