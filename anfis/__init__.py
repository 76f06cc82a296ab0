"""A first-order Takagi–Sugeno ANFIS (Jang 1993) in PyTorch for the self-motion: membership
functions (:mod:`~anfis.membership`), the network (:mod:`~anfis.model`), hybrid learning
(:mod:`~anfis.train`), its training data (:mod:`~anfis.data`) and the nets as policies
(:mod:`~anfis.policy`)."""
