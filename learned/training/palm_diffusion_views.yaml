# palm-diffusion fine-tuned on what a camera gives (issue 29, item 2): from the weights shipped
# before it (init_from; their sha256 goes into the new weights' provenance note), 1000 more
# steps, half the draws from one or two cached tabletop views (`make training-views`), in the
# cloud frame K behind the views' centroids, the other half whole clouds as before.
#   palmgrasp train diffusion --out runs/palm_diffusion_views --config learned/training/palm_diffusion_views.yaml
init_from: learned/weights/palm_diffusion
view_corpus: runs/training/views
view_fraction: 0.5
steps: 1000
optim:
  lr: 3.0e-4
  warmup_steps: 50
threads: 2
