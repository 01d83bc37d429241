"""A second renderer of the bench, independent of pybullet's: numpy ray casting of analytic
primitives, physically based shading and camera effects, used to test perception on images
it was not trained on."""
