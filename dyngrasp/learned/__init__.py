"""The learned geometry module (GSNet-shaped, CPU-real-time): network, training, detector."""
