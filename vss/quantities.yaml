relation:
  definition: Relation between two physical quantities
