"""twinsph.gpu: the CuPy mirror of twinsph.reference (CUDA kernels through cupy.RawModule)."""
