"""The tactile side of the learned models: one reading of all taxels (`reading`), the graph and
MLP encoders of a settled signature (`encoder`), their pretraining objectives (`pretraining`)
and the corpus of signatures they are trained on (`corpus`). The skin model that produces a
reading in simulation is the station's (`diagrams.systems.skin_field`)."""
