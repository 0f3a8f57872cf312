// CPU-only builds: the CUDA entry points report that the backend is absent.
