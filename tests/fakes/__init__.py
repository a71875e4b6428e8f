"""Faithful fakes of the vendor SDKs and devices we cannot reach from CI."""
