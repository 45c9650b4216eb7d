# Per batch of motions: web videos (H.264 MP4, faststart) with faces blurred, posters, thumbnail
# strips.


rule video:
    input:
        ingest=stage_record("ingest"),
        sample=sample_folder,
    output:
        LAYOUT.batch_record("video", "{batch}"),
    params:
        motions=batch_motions,
        timeout_s=OPTIONS.stage_timeout_s,
        options=OPTIONS.video,
    log:
        LAYOUT.log("video", "{batch}.log"),
    benchmark:
        LAYOUT.benchmark("video", "{batch}.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/video.py"
