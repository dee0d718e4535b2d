"""Scoring denoisers against references: ``metrics`` (relMSE, MSE, MAPE, SSIM, PSNR, HDR-FLIP),
``floor`` (the reference's own noise), ``method`` (a denoiser under a name and its inputs),
``loop.score`` (the one loop over items and spps) and ``aggregate`` (means, report rows).
Ranked below ``train``: training validation scores through it as the evaluation does."""
