"""The temporal association module (the paper's): one feature vector per grasp, trained so
that grasps near each other in their object's frame have a high cosine similarity."""
