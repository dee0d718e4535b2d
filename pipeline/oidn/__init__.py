"""OIDN's network family in torch and OIDN run with user weights (``docs/oidn.md``).

``tza`` reads and writes OIDN's weight files; ``weights`` finds OIDN's networks in the installed
library (``NETWORKS``, ``stock_weights``); ``network`` is the U-Net in three sizes; ``transfer``
OIDN's input and output processing; ``denoiser.OIDNNetwork`` the network with its inputs;
``runtime`` runs OIDN's filter, with a TZA blob as its weights where given.
"""
