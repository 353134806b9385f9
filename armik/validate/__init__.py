"""Does the arm look human? The paper's experiments and the measured people, scored honestly.

``armik validate`` (`report`) runs both parts and writes one Markdown report with its figures
(docs/validation.md is its tables, copied by `docs_sync`):

* **The paper's experiments** (`experiments`, `figure_methods`): Wang (1999) §3, the cylinder
  grasp and Table 1, and §4, Fig. 3 and Fig. 4, answered by every armik method and a DLS baseline.
* **Measured people** (`reference_data`, `measured`): the elbows of 8 people reaching and
  grasping, predicted leave-one-person-out (`protocol`) by armik's methods and by baselines that
  are fitted only on the other people (`predictors`, `baselines`, `soechting_flanders`, in report
  order in `registry`); scored per task with intervals over people (`scores`, `bootstrap`).
* **Fitting** what armik ships: the Eq. (3) weights (`fit`, ``armik fit-weights``) and the human
  swivel prior (`prior_fit`, ``armik fit-prior``), each scored on people it was not fitted on.
* **Ergonomics** (`ergonomics`): RULA, REBA, ISO 11226 and EN 1005-4 scores of a posture.

Report text and figures: `report_sections`, `report_measured`, `figures`; the commands:
`command`, `prior_command`.
"""
