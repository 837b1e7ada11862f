"""What a person reads, by product: matplotlib figures (``figures``), the study's HTML report
(``report``) and the meshcat 3D scene with its live viewer, offline page and videos (``scene``);
beside them the output folder and its manifest, the laws' colours and a run's JSON series."""
