"""The paper's experiments as one evaluation suite (DreamWaQ++ Sec. Experimental Results, Ablation Study)."""
