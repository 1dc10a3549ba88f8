"""What the plant and the controllers both use: the kernel marker, the settings base, the
servo's orifice math, the leg's load model, the Fourier kernel and the signal generators.
Nothing here imports MuJoCo."""
