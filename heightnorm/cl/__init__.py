"""OpenCL plumbing: devices, contexts, program builds, host memory."""
