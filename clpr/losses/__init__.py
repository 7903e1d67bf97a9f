"""Place-recognition losses on masks (not class labels): ``loss(emb, pos_mask, neg_mask)``."""
